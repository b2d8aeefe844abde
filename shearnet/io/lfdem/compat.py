"""Run LF_DEM cases: translate an LF_DEM parameter file plus ``-r``/``-s`` into a shearnet
configuration (the engine then runs the same simulation).

Values are resolved to LF_DEM's internal units by :func:`~shearnet.io.lfdem.params.convert_units`
and passed on with the ``h`` suffix (hydro = internal units under rate control), so no
quantity is converted twice. Output sampling comes from ``time_interval_output_data``
(``/rheology``) and ``time_interval_output_config`` (``/frames``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ...config import default_config, merge
from ...errors import ConfigError, InputFileError
from ...units import Units
from .params import check_supported, convert_units, read_lfdem_params

FRICTION_MODELS = {0: "frictionless", 1: "coulomb", 2: "critical_load", 3: "critical_load"}


def lfdem_to_config(param_file: str | Path, configuration: str | Path, *, rate: str | None = None,
                    stress: str | None = None) -> dict[str, Any]:
    """shearnet config equivalent to ``LF_DEM [-r RATE | -s STRESS] CONFIGURATION PARAMETERS``."""
    if (rate is None) == (stress is None):
        raise ConfigError("give exactly one of -r RATE (e.g. 0.1cl) or -s STRESS (e.g. 5r)")
    params = read_lfdem_params(param_file)
    check_supported(params, str(param_file))
    control = "rate" if rate is not None else "stress"
    units = Units.from_argument(control, rate if rate is not None else stress)
    res = convert_units(params, units, filename=str(param_file))
    v = res.values
    # values are in LF_DEM's internal units: hydro under rate control, the imposed
    # stress's own force scale under stress control (spec §1.5)
    iu = units.internal_unit

    def _q(x: float) -> str:
        """``x`` as a quantity in the internal unit."""
        return f"{x!r}{iu}"

    for key in ("time_end", "time_interval_output_data", "time_interval_output_config"):
        if key not in res.strain_keys:
            raise InputFileError(f"{param_file}: {key} must be a strain (suffix 'h') under stress control; "
                                 "shearnet's output clocks run on strain")
    if v.get("auto_determine_knkt"):
        raise InputFileError(f"{param_file}: auto_determine_knkt = true is not supported by shearnet; "
                             "give kn and kt explicitly")
    if v.get("mu_rolling", 0) > 0 and int(v["friction_model"]) != 1:
        raise InputFileError(f"{param_file}: rolling friction (mu_rolling > 0) needs friction_model = 1 (LF_DEM rule)")
    fm = int(v["friction_model"])
    if fm not in FRICTION_MODELS:
        raise InputFileError(f"{param_file}: friction_model = {fm} is not supported (0, 1, 2 or 3)")
    contact: dict[str, Any] = {
        "model": FRICTION_MODELS[fm], "kn": _q(v["kn"]), "kt": _q(v["kt"]),
        "contact_relaxation_time": _q(v["contact_relaxation_time"]),
        "contact_relaxation_time_tan": _q(v["contact_relaxation_time_tan"]),
    }
    if fm == 1:
        contact.update(mu=v["mu_static"], mu_dynamic=v["mu_dynamic"])
        if v.get("mu_rolling", 0) > 0:
            contact.update(mu_rolling=v["mu_rolling"], kr=_q(v["kr"]))
    elif fm in (2, 3):
        if not v.get("critical_load", 0) > 0:
            raise InputFileError(f"{param_file}: friction_model = {fm} (critical load) needs a critical load: "
                                 "run with -r X cl or set critical_load")
        contact.update(mu=math.inf if fm == 3 else v["mu_static"], critical_load=_q(v["critical_load"]))
    forces = []
    if v.get("repulsion", 0) > 0:
        forces.append({"model": "repulsion", "amplitude": _q(v["repulsion"]), "length": v["repulsive_length"],
                       "max_length": v["repulsive_max_length"]})
    integ = {"method": "euler" if int(v["integration_method"]) == 0 else "predictor_corrector",
             "disp_max": v["disp_max"], "fixed_dt": bool(v["fixed_dt"]), "dt": v["dt"],
             "dt_min": v["dt_min"], "dt_max": v["dt_max"]}
    raw = {
        "system": {"configuration": str(Path(configuration).resolve())},
        "flow": {"control": units.control, control: units.imposed, "unit": units.scale},
        "hydro": {"lubrication": v["lubrication_model"], "delta": v["lub_reduce_parameter"],
                  "lub_max_gap": v["lub_max_gap"], "sd_coeff": v["sd_coeff"],
                  "interaction_range": v["interaction_range"]},
        "contact": contact,
        "forces": forces,
        "integrator": integ,
        # LF_DEM has no overlap guard and its own reference run reaches 12.7 % of a radius
        # (min reduced gap −0.106); keep only a guard against blow-ups
        "run": {"strain": v["time_end"], "sample_interval": v["time_interval_output_data"],
                "frame_interval": v["time_interval_output_config"], "max_overlap": 0.5},
    }
    return merge(default_config(), raw, source=str(param_file))

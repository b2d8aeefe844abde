"""What LF_DEM knows about each parameter key: kind, default, support status (spec §12).

Every key LF_DEM knows is in :data:`KEYS` with its kind, default and whether shearnet
supports it:

* ``supported`` – shearnet implements it;
* ``ignored``   – LF_DEM output-format switches without meaning for shearnet's HDF5 output
  (accepted; :func:`~shearnet.io.lfdem.params.ignored_keys` lists them so the CLI may warn);
* ``unsupported`` – physics or modes shearnet does not implement (Brownian motion, cohesion,
  magnetic particles, adhesion, walls, log-time output, ...).

Aliases (:data:`ALIASES`) are folded onto the canonical name (``repulsiveforce_length`` is
the v2.0 spelling of ``repulsive_length``; LF_DEM's newest sources prefix output keys with
``output.``). :data:`SCALE_KEYS` names the key that defines each force scale (the meaning of
each unit suffix is :data:`shearnet.units.UNIT_SUFFIXES`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["KeySpec", "KEYS", "ALIASES", "DEFAULTS", "SCALE_KEYS", "KEY_SCALES", "SUPPORTED", "IGNORED",
           "UNSUPPORTED", "canonical_key"]

#: which key defines the force scale named by a suffix
SCALE_KEYS: dict[str, str] = {
    "r": "repulsion",
    "cl": "critical_load",
    "b": "brownian",
    "c": "cohesion",
    "ft": "ft_max",
    "m": "magnetic",
    "kn": "kn",
    "kt": "kt",
    "kr": "kr",
}
#: the reverse: key → suffix of the scale it defines
KEY_SCALES: dict[str, str] = {v: k for k, v in SCALE_KEYS.items()}

SUPPORTED, IGNORED, UNSUPPORTED = "supported", "ignored", "unsupported"

# kinds: bool, int, float (dimensionless), str; force, time, strain (time or strain): a unit
# suffix is required (as in LF_DEM); itime: a time, without suffix in internal units (dt)
_KINDS = ("bool", "int", "float", "str", "force", "time", "strain", "itime")


@dataclass(frozen=True)
class KeySpec:
    """What LF_DEM (and shearnet) know about one parameter key.

    ``default``/``default_unit`` are LF_DEM HEAD's defaults (spec §12); a ``default_unit``
    of ``None`` on a dimensional key means "the run's input unit". ``check`` returns an
    error text for an out-of-range value, or ``None``.
    """

    name: str
    kind: str
    default: Any
    default_unit: str | None = None
    status: str = SUPPORTED
    doc: str = ""
    choices: tuple | None = None
    check: Callable[[Any], str | None] | None = field(default=None, compare=False, repr=False)

    @property
    def dimensional(self) -> bool:
        return self.kind in ("force", "time", "strain", "itime")


def _pos(v):
    return None if v > 0 else "must be > 0"


def _nonneg(v):
    return None if v >= 0 else "must be >= 0"


def _pos_or_off(v):
    return None if (v > 0 or v == -1) else "must be > 0, or -1 (off / automatic)"


def _mu_dyn(v):
    return None if (v >= 0 or v == -1) else "must be >= 0, or -1 (= mu_static)"


def _lub_gap(v):
    return None if 0 < v else "must be > 0"


def _spec(name, kind, default, unit=None, status=SUPPORTED, doc="", choices=None, check=None):
    assert kind in _KINDS, kind
    return KeySpec(name, kind, default, unit, status, doc, choices, check)


_SPECS: list[KeySpec] = [
    # --- hydrodynamics (spec §4) ---
    _spec("lubrication_model", "str", "tangential", doc="none / normal / tangential (§4.3)",
          choices=("none", "normal", "tangential")),
    _spec("lub_reduce_parameter", "float", 1e-3, doc="δ, regularisation of 1/ξ and ln(1/ξ)", check=_pos),
    _spec("lub_max_gap", "float", 0.5, doc="ξ_max, lubrication / interaction cut-off", check=_lub_gap),
    _spec("interaction_range", "float", -1.0, doc="-1: (2+ξ_max)ā (§3.2)", check=_pos_or_off),
    _spec("sd_coeff", "float", 1.0, doc="Stokes drag multiplier", check=_pos),
    # --- contacts and friction (spec §5) ---
    _spec("friction_model", "int", 1, doc="0 none, 1 Coulomb, 2 critical load, 3 CL + μ=∞",
          choices=(0, 1, 2, 3)),
    _spec("mu_static", "float", 1.0, doc="static friction coefficient", check=_nonneg),
    _spec("mu_dynamic", "float", -1.0, doc="dynamic friction coefficient (-1: = mu_static)", check=_mu_dyn),
    _spec("mu_rolling", "float", 0.0, doc="rolling friction coefficient", check=_nonneg),
    _spec("kn", "force", 2000.0, None, doc="normal stiffness (input units)", check=_pos),
    _spec("kt", "force", 0.5, "kn", doc="tangential stiffness", check=_pos),
    _spec("kr", "force", 0.0, "kn", doc="rolling stiffness", check=_nonneg),
    _spec("contact_relaxation_time", "time", 1e-3, None, doc="t_n of the normal dashpot (≤0: 1/δ) §4.7"),
    _spec("contact_relaxation_time_tan", "time", -1.0, None, doc="t_t of the tangential dashpot (≤0: ln(1/δ))"),
    _spec("auto_determine_knkt", "bool", False, doc="adapt kn, kt during the run (§5.7)"),
    _spec("overlap_target", "float", 0.05, check=_pos, doc="§5.7"),
    _spec("disp_tan_target", "float", 0.05, check=_pos_or_off, doc="§5.7 (-1: kt = kn)"),
    _spec("memory_strain_avg", "float", 0.01, check=_pos, doc="§5.7"),
    _spec("memory_strain_k", "float", 0.02, check=_pos, doc="§5.7"),
    _spec("start_adjust", "float", 0.2, check=_nonneg, doc="§5.7, strain"),
    _spec("min_kn_auto_det", "force", 1e3, None, check=_pos, doc="§5.7 lower bound for kn"),
    _spec("max_kn_auto_det", "force", 1e6, None, check=_pos, doc="§5.7 upper bound for kn"),
    _spec("min_kt_auto_det", "force", 1e3, None, check=_pos, doc="§5.7 lower bound for kt"),
    _spec("max_kt_auto_det", "force", 1e6, None, check=_pos, doc="§5.7 upper bound for kt"),
    _spec("min_dt_auto_det", "float", 1e-7, check=_pos, doc="§5.7 dt bound"),
    _spec("max_dt_auto_det", "float", 1e-3, check=_pos, doc="§5.7 dt bound"),
    # --- force scales defined in the parameter file ---
    _spec("repulsion", "force", 0.0, None, doc="repulsion amplitude F_R (§6)", check=_nonneg),
    _spec("critical_load", "force", 0.0, None, doc="critical load F_CL (§5.4)", check=_nonneg),
    # --- repulsion (spec §6) ---
    _spec("repulsive_length", "float", 0.05, doc="λ, Debye length of the repulsion", check=_pos),
    _spec("repulsive_max_length", "float", -1.0, doc="hard cap of the repulsion range (-1: none)",
          check=_pos_or_off),
    # --- integration (spec §7) ---
    _spec("integration_method", "int", 1, doc="0 Euler, 1 predictor–corrector", choices=(0, 1)),
    _spec("disp_max", "float", 1e-3, doc="max displacement per step (a)", check=_pos),
    _spec("dt", "itime", 1e-4, None, doc="initial (or fixed) time step (no suffix: internal units)",
          check=_pos),
    _spec("fixed_dt", "bool", False, doc="use dt as a fixed time step"),
    _spec("dt_min", "itime", -1.0, None, doc="lower clamp of the adaptive dt (-1: none)", check=_pos_or_off),
    _spec("dt_max", "itime", -1.0, None, doc="upper clamp of the adaptive dt (-1: none)", check=_pos_or_off),
    _spec("time_end", "strain", 10.0, "h", doc="end of the run (h: strain)", check=_pos),
    # --- output (spec §10) ---
    _spec("time_interval_output_data", "strain", 0.01, "h", doc="rheology sampling interval", check=_pos),
    _spec("time_interval_output_config", "strain", 0.1, "h", doc="frame sampling interval", check=_pos),
    _spec("origin_zero_flow", "bool", True, doc="re-centre output positions (§10)"),
    _spec("out_data_particle", "bool", True, doc="write per-particle frames"),
    _spec("out_data_interaction", "bool", True, doc="write interaction frames"),
    _spec("out_particle_stress", "str", "", doc='per-particle stress groups, e.g. "tlc"'),
    _spec("theta_shear", "float", 0.0, status=UNSUPPORTED, doc="shear direction in the x–y plane (only 0)"),
    _spec("simulation_mode", "int", 0, status=UNSUPPORTED, doc="LF_DEM special modes (only 0)"),
    _spec("flow_type", "str", "shear", status=UNSUPPORTED, doc="only simple shear"),
    # --- LF_DEM output switches without meaning for shearnet ---
    _spec("out_binary_conf", "bool", False, status=IGNORED, doc="LF_DEM binary snapshots"),
    _spec("out_data_vel_components", "bool", False, status=IGNORED),
    _spec("out_gsd", "bool", True, status=IGNORED),
    _spec("out_na_vel", "bool", False, status=IGNORED),
    _spec("out_na_disp", "bool", False, status=IGNORED),
    _spec("new_material_functions", "bool", False, status=IGNORED),
    _spec("relative_position_view", "bool", False, status=IGNORED),
    _spec("effective_coordination_number", "bool", False, status=IGNORED),
    _spec("recording_start", "float", 1.0, status=IGNORED),
    _spec("nb_output_data_log_time", "int", 100, status=IGNORED),
    _spec("nb_output_config_log_time", "int", 100, status=IGNORED),
    _spec("initial_log_time", "strain", 1e-4, "h", status=IGNORED),
    # --- LF_DEM physics and modes shearnet does not implement ---
    _spec("log_time_interval", "bool", False, status=UNSUPPORTED, doc="logarithmic output times"),
    _spec("brownian", "force", 0.0, None, status=UNSUPPORTED, doc="Brownian force scale"),
    _spec("Pe_switch", "float", 5.0, status=UNSUPPORTED, doc="Brownian low-Péclet mode"),
    _spec("brownian_relaxation_time", "float", 1.0, status=UNSUPPORTED),
    _spec("cohesion", "force", 0.0, None, status=UNSUPPORTED, doc="cohesive force scale"),
    _spec("magnetic", "force", 0.0, None, status=UNSUPPORTED, doc="magnetic force scale"),
    _spec("magnetic_type", "int", 0, status=UNSUPPORTED),
    _spec("magnetic_field_type", "int", 0, status=UNSUPPORTED),
    _spec("magnetic_interaction_range", "float", 20.0, status=UNSUPPORTED),
    _spec("external_magnetic_field_type", "int", 0, status=UNSUPPORTED),
    _spec("ratio_nonmagnetic", "float", 0.0, status=UNSUPPORTED),
    _spec("ft_max", "force", 1.0, None, status=UNSUPPORTED, doc="friction models 5/6"),
    _spec("adhesion", "force", 0.0, None, status=UNSUPPORTED),
    _spec("TA_adhesion.adhesion_range", "float", 1e-2, status=UNSUPPORTED),
    _spec("TA_adhesion.adhesion_max_force", "force", 0.0, None, status=UNSUPPORTED),
    _spec("TA_adhesion.activation_time", "time", 0.0, None, status=UNSUPPORTED),
    _spec("vdW_coeffient", "float", -1.0, status=UNSUPPORTED),
    _spec("vdW_singularity_cutoff", "float", 0.1, status=UNSUPPORTED),
    _spec("monolayer", "bool", False, status=UNSUPPORTED, doc="2D monolayer"),
    _spec("cross_shear", "bool", False, status=UNSUPPORTED),
    _spec("strain_reversal", "float", 1.0, status=UNSUPPORTED),
    _spec("event_handler", "str", "", status=UNSUPPORTED),
    _spec("rest_threshold", "float", 1e-4, status=UNSUPPORTED),
    _spec("np_fixed", "int", 0, status=UNSUPPORTED, doc="particles with imposed velocity (walls)"),
    _spec("boundary_conditions", "int", 0, status=UNSUPPORTED),
    _spec("solvent_flow", "bool", False, status=UNSUPPORTED),
    _spec("body_force", "bool", False, status=UNSUPPORTED),
    _spec("body_force_angle", "float", 0.0, status=UNSUPPORTED),
    _spec("smooth_lubrication", "bool", False, status=UNSUPPORTED),
    _spec("keep_input_strain", "bool", False, status=UNSUPPORTED),
    _spec("check_static_force_balance", "bool", False, status=UNSUPPORTED),
    _spec("magic_angle", "float", 0.0, status=UNSUPPORTED, doc="extensional flow"),
    _spec("dt_jamming", "time", -1.0, None, status=UNSUPPORTED),
    _spec("unscaled_contactmodel", "bool", False, status=UNSUPPORTED),
    _spec("stress_scaled_contactmodel", "bool", False, status=UNSUPPORTED),
    _spec("rolling_friction", "bool", False, status=UNSUPPORTED, doc="old switch; use mu_rolling"),
    _spec("sj_disp_max_shrink_factor", "float", 1.1, status=UNSUPPORTED),
    _spec("sj_disp_max_goal", "float", 1e-6, status=UNSUPPORTED),
    _spec("sj_shear_rate", "float", 0.0, status=UNSUPPORTED),
    _spec("sj_velocity", "float", 1e-3, status=UNSUPPORTED),
    _spec("sj_check_count", "int", 500, status=UNSUPPORTED),
    _spec("sj_reversal_repetition", "int", 10, status=UNSUPPORTED),
    _spec("sj_program_file", "str", "", status=UNSUPPORTED),
    _spec("mesh_nx", "int", 20, status=UNSUPPORTED),
    _spec("mesh_nz", "int", 20, status=UNSUPPORTED),
]

#: every key LF_DEM knows, by canonical name
KEYS: dict[str, KeySpec] = {s.name: s for s in _SPECS}

#: other spellings → canonical name (older LF_DEM versions)
ALIASES: dict[str, str] = {
    "repulsiveforce_length": "repulsive_length",
    "repulsion_amplitude": "repulsion",
    "repulsive_amplitude": "repulsion",
    "critical_load_amplitude": "critical_load",
    "cohesion_amplitude": "cohesion",
    "brownian_amplitude": "brownian",
    "magnetic_amplitude": "magnetic",
    "min_kn": "min_kn_auto_det",
    "max_kn": "max_kn_auto_det",
    "min_kt": "min_kt_auto_det",
    "max_kt": "max_kt_auto_det",
    "min_dt": "min_dt_auto_det",
    "max_dt": "max_dt_auto_det",
}
for _k in list(KEYS):
    if _k.startswith("out") or _k in ("origin_zero_flow", "relative_position_view", "log_time_interval",
                                      "nb_output_data_log_time", "nb_output_config_log_time",
                                      "initial_log_time", "time_interval_output_data",
                                      "time_interval_output_config", "new_material_functions",
                                      "effective_coordination_number", "recording_start"):
        ALIASES["output." + _k] = _k
del _k

#: LF_DEM HEAD defaults (spec §12): canonical key → (value, unit); unit None = input unit
DEFAULTS: dict[str, tuple[Any, str | None]] = {s.name: (s.default, s.default_unit) for s in _SPECS}


def canonical_key(key: str) -> str | None:
    """Canonical name of an LF_DEM key (aliases folded), or ``None`` if unknown."""
    if key in KEYS:
        return key
    return ALIASES.get(key)

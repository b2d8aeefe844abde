"""Contact force models: frictionless, Coulomb and critical-load contacts (spec §5).

All three share one set of numba kernels (:mod:`.kernels`); they differ in the friction
law code and in what the engine must compute for them (``needs``): a frictionless
contact needs no slip velocities, no tangential stretch history and no rotational
coupling through friction.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import ConfigError
from ..interfaces import ForceModel, PairForces
from ..units import parse_quantity
from ..contact import kernels as K

if TYPE_CHECKING:  # pragma: no cover
    from ..engine.simulation import Simulation


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"contact parameter {name} must be a positive finite number, got {value!r}")
    return value


class ContactModel(ForceModel):
    """Linear normal and tangential springs with a dashpot (spec §5.1–§5.2, §4.7).

    Parameters are in the run's force units unless a suffix says otherwise
    (``kn = "10000h"``); ``kt`` may be relative to kn (``"0.5kn"``, the default).
    Relaxation times ≤ 0 mean "use the lubrication value at contact" (c_n = 1/δ).
    """

    group: ClassVar[str] = "contact"
    law: ClassVar[int] = K.LAW_NONE
    needs: ClassVar[frozenset[str]] = frozenset({"contacts", "dashpot"})
    param_names: ClassVar[tuple[str, ...]] = (
        "kn", "kt", "contact_relaxation_time", "contact_relaxation_time_tan", "stretch_transport",
    )
    #: units of the dimensional parameters (shearnet.schema.UNIT_WORDS), for docs/config.md
    param_units: ClassVar[dict[str, str]] = {"kn": "force", "kt": "force", "contact_relaxation_time": "time",
                                             "contact_relaxation_time_tan": "time"}

    def __init__(self, kn: float | str = 2000.0, kt: float | str = "0.5kn",
                 contact_relaxation_time: float | str = 1e-3,
                 contact_relaxation_time_tan: float | str = -1.0,
                 stretch_transport: str = "project") -> None:
        if stretch_transport not in ("project", "rotate"):
            raise ConfigError(f"stretch_transport must be 'project' (LF_DEM) or 'rotate', got {stretch_transport!r}")
        #: how ξ_t follows the contact normal: LF_DEM projects it, "rotate" keeps its length
        self.stretch_transport = stretch_transport
        self.kn = kn
        self.kt = kt
        self.contact_relaxation_time = contact_relaxation_time
        self.contact_relaxation_time_tan = contact_relaxation_time_tan
        parse_quantity(kn, "kn")
        parse_quantity(kt, "kt")
        parse_quantity(contact_relaxation_time, "contact_relaxation_time")
        parse_quantity(contact_relaxation_time_tan, "contact_relaxation_time_tan")
        # internal values, set by bind()
        self.kn_i = self.kt_i = self.cn = self.ct = 0.0
        self.fcl_i = 0.0

    @property
    def frictional(self) -> bool:
        """False when the law can never produce a tangential force (μ = 0): the engine then
        skips slip velocities, stretch history and tangential springs altogether."""
        return self.law_code != K.LAW_NONE

    @property
    def law_code(self) -> int:
        return K.LAW_NONE if getattr(self, "mu", 1.0) == 0 else self.law

    def bind(self, sim: "Simulation") -> None:
        u = sim.units
        v, s = parse_quantity(self.kn, "kn")
        self.kn_i = _positive("kn", u.force(v, s))
        v, s = parse_quantity(self.kt, "kt")
        self.kt_i = _positive("kt", v * self.kn_i if s == "kn" else u.force(v, s))
        tn_v, tn_s = parse_quantity(self.contact_relaxation_time, "contact_relaxation_time")
        tt_v, tt_s = parse_quantity(self.contact_relaxation_time_tan, "contact_relaxation_time_tan")
        hp = sim.hydro
        delta = hp.delta
        if tn_v > 0:
            self.cn = 4.0 * self.kn_i * u.time(tn_v, tn_s)
        else:
            if hp.lubrication == "none":
                raise ConfigError("contact_relaxation_time <= 0 takes the dashpot from the lubrication, "
                                  "which is off (lubrication = 'none'): give a positive relaxation time")
            self.cn = 1.0 / delta
        if not self.frictional and hp.lubrication == "normal":
            self.ct = 0.0
        elif tt_v > 0:
            if hp.lubrication != "none":
                raise ConfigError("contact_relaxation_time_tan > 0 is only allowed without lubrication "
                                  "(LF_DEM rule); set it <= 0 to use ln(1/δ)")
            self.ct = 6.0 * self.kt_i * u.time(tt_v, tt_s)
        else:
            self.ct = math.log(1.0 / delta) if delta < 1 else 0.0

    # the friction-law parameters of subclasses
    def _law_args(self) -> tuple[float, float, float, int]:
        return 0.0, 0.0, 0.0, K.BOUND_SHIFTED

    def update(self, state, pairs, dt: float = 0.0, subset: np.ndarray | None = None) -> None:
        """Contact on/off, projection and friction law on the current geometry (spec §5.3–§5.4)."""
        mu_s, mu_d, fcl, bound = self._law_args()
        if subset is None:
            K.friction_law(pairs.i, pairs.j, pairs.n, pairs.xi, pairs.state, state.radius, pairs.xt,
                           pairs.fn, self.kn_i, self.kt_i, mu_s, mu_d, fcl, self.law_code, bound)
            return
        st, xt, fn = pairs.state[subset], pairs.xt[subset], pairs.fn[subset]
        K.friction_law(pairs.i[subset], pairs.j[subset], pairs.n[subset], pairs.xi[subset], st,
                       state.radius, xt, fn, self.kn_i, self.kt_i, mu_s, mu_d, fcl, self.law_code, bound)
        pairs.state[subset], pairs.xt[subset], pairs.fn[subset] = st, xt, fn

    def forces(self, state, pairs) -> PairForces:
        f, ti, tj = K.spring_forces(pairs.i, pairs.j, pairs.n, pairs.xi, pairs.state, state.radius,
                                    pairs.xt, self.kn_i, self.kt_i)
        ai, aj = state.radius[pairs.i], state.radius[pairs.j]
        return PairForces(f, ti, tj, ai / (ai + aj))


class FrictionlessContact(ContactModel):
    """μ = 0: normal spring and dashpot only; every contact is in state 1."""

    name = "frictionless"


class CoulombContact(ContactModel):
    """Coulomb friction |F_t| ≤ μ f_n with static/dynamic μ (LF_DEM friction_model 1),
    optionally with rolling resistance |F_r| ≤ μ_r f_n (spec §5.5; ``mu_rolling > 0``,
    ``kr > 0``). μ = 0 is a frictionless contact; use ``"frictionless"`` to skip the
    tangential machinery entirely."""

    name = "coulomb"
    law = K.LAW_COULOMB
    needs = frozenset({"contacts", "dashpot", "tangential"})
    param_names = ContactModel.param_names + ("mu", "mu_dynamic", "mu_rolling", "kr")
    param_units = {**ContactModel.param_units, "kr": "force"}

    def __init__(self, mu: float = 1.0, mu_dynamic: float = -1.0, mu_rolling: float = 0.0,
                 kr: float | str = "0.5kn", **kw) -> None:
        super().__init__(**kw)
        for k, v in (("mu", mu), ("mu_rolling", mu_rolling)):
            if not (isinstance(v, (int, float)) and v >= 0):
                raise ConfigError(f"friction coefficient {k} must be >= 0 (or inf), got {v!r}")
        if mu_dynamic >= 0 and mu_dynamic > mu:
            raise ConfigError(f"mu_dynamic ({mu_dynamic}) must not exceed mu ({mu})")
        self.mu = float(mu)
        self.mu_dynamic = float(mu_dynamic)
        self.mu_rolling = float(mu_rolling)
        self.kr = kr
        parse_quantity(kr, "kr")
        self.kr_i = 0.0
        if self.mu_rolling > 0:
            self.needs = self.needs | {"rolling"}

    def bind(self, sim) -> None:
        super().bind(sim)
        if self.mu_rolling > 0:
            v, s = parse_quantity(self.kr, "kr")
            self.kr_i = _positive("kr", v * self.kn_i if s == "kn" else sim.units.force(v, s))

    def update(self, state, pairs, dt: float = 0.0, subset=None) -> None:
        super().update(state, pairs, dt, subset)
        if self.mu_rolling > 0 and subset is None:
            K.rolling_law(pairs.i, pairs.j, pairs.state, state.radius, pairs.xr, pairs.fn, self.kr_i, self.mu_rolling)

    def forces(self, state, pairs) -> PairForces:
        pf = super().forces(state, pairs)
        if self.mu_rolling > 0:
            K.add_rolling_torques(pairs.i, pairs.j, pairs.n, pairs.state, state.radius, pairs.xr, self.kr_i,
                                  pf.torque_i, pf.torque_j)
        return pf

    def _law_args(self):
        mud = self.mu if self.mu_dynamic < 0 else self.mu_dynamic
        return self.mu, mud, 0.0, K.BOUND_SHIFTED


class CriticalLoadContact(ContactModel):
    """Critical-load model: frictionless below F_CL, Coulomb above (spec §5.4).

    ``clm_bound = "shifted"`` (LF_DEM) bounds |F_t| by μ(f_n − F_CL); ``"plain"`` by μ f_n.
    ``critical_load`` is F_CL in the run's force units (1 when the run is in ``cl`` units).
    """

    name = "critical_load"
    law = K.LAW_CRITICAL_LOAD
    needs = frozenset({"contacts", "dashpot", "tangential"})
    param_names = ContactModel.param_names + ("mu", "critical_load", "clm_bound")
    param_units = {**ContactModel.param_units, "critical_load": "force"}

    def __init__(self, mu: float = 1.0, critical_load: float | str = "1cl", clm_bound: str = "shifted", **kw) -> None:
        super().__init__(**kw)
        if not (mu >= 0):
            raise ConfigError(f"friction coefficient mu must be >= 0 (or inf), got {mu!r}")
        if clm_bound not in ("shifted", "plain"):
            raise ConfigError(f"clm_bound must be 'shifted' (LF_DEM) or 'plain', got {clm_bound!r}")
        self.mu = float(mu)
        self.critical_load = critical_load
        self.clm_bound = clm_bound
        parse_quantity(critical_load, "critical_load")

    def bind(self, sim) -> None:
        super().bind(sim)
        v, s = parse_quantity(self.critical_load, "critical_load")
        self.fcl_i = _positive("critical_load", sim.units.force(v, s))  # bare: the run's unit

    @property
    def law_code(self) -> int:
        if self.mu == 0:
            return K.LAW_NONE
        return K.LAW_CRITICAL_LOAD_INF if math.isinf(self.mu) else K.LAW_CRITICAL_LOAD

    def _law_args(self):
        bound = K.BOUND_SHIFTED if self.clm_bound == "shifted" else K.BOUND_PLAIN
        return self.mu, self.mu, self.fcl_i, bound

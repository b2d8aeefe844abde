"""The built-in contact models: frictionless, Coulomb and critical-load contacts (spec §5).

All are LF_DEM's linear springs with a dashpot (:class:`SpringContact`) on the
:class:`~shearnet.interfaces.ContactModel` template, whose update and forces run the numba
kernels of :mod:`shearnet.contact.kernels`; they differ in the friction bound and in what the
engine must compute for them (``needs``): a frictionless contact needs no slip velocities, no
tangential stretch history and no rotational coupling through friction.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..contact import kernels as K
from ..contact.stiffness import max_stretch_fraction, stiffened, target_fraction
from ..errors import ConfigError
from ..interfaces import ContactModel, FrictionBound, PairForces
from ..units import parse_quantity

if TYPE_CHECKING:  # pragma: no cover
    from ..engine.simulation import Simulation


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"[contact] {name} must be a positive finite number, got {value!r}")
    return value


class SpringContact(ContactModel):
    """Linear normal and tangential springs with a dashpot (spec §5.1–§5.2, §4.7).

    Parameters are in the run's force units unless a suffix says otherwise
    (``kn = "10000h"``); ``kt`` may be relative to kn (``"0.5kn"``, the default).
    Relaxation times ≤ 0 mean "use the lubrication value at contact" (c_n = 1/δ).

    ``kn = "auto"`` / ``kt = "auto"``: the stiffness starts at ``kn_min`` (kt at kn_min/2) and
    rises during the run, up to ``kn_max``, until the largest overlap (tangential stretch) no
    longer exceeds ``overlap_target`` (``stretch_target``), fractions of the smaller radius; it
    never softens (:mod:`shearnet.contact.stiffness`). A ``kt`` relative to kn follows an
    adapted kn.
    """

    param_names: ClassVar[tuple[str, ...]] = (
        "kn", "kt", "contact_relaxation_time", "contact_relaxation_time_tan", "stretch_transport",
        "overlap_target", "stretch_target", "kn_min", "kn_max",
    )
    #: units of the dimensional parameters (shearnet.schema.UNIT_WORDS), for docs/config.md
    param_units: ClassVar[dict[str, str]] = {"kn": "force", "kt": "force", "contact_relaxation_time": "time",
                                             "contact_relaxation_time_tan": "time", "kn_min": "force",
                                             "kn_max": "force"}
    param_docs: ClassVar[dict[str, str]] = {
        "kn": 'normal spring stiffness; "auto": adapted during the run to keep the largest overlap at overlap_target',
        "kt": 'tangential spring stiffness ("0.5kn": half of kn, following an adapted kn); "auto": adapted to keep '
              "the largest tangential stretch at stretch_target, from kn_min/2, never softened",
        "contact_relaxation_time": "normal dashpot: the spring's relaxation time (≤ 0: the lubrication "
                                   "resistance at contact, 1/δ)",
        "contact_relaxation_time_tan": "tangential dashpot, the same (≤ 0: the lubrication value)",
        "stretch_transport": 'the tangential stretch carried to the new tangent plane each step: "project" '
                             '(LF_DEM) or "rotate"; one of `"project"`, `"rotate"`',
        "overlap_target": "kn = \"auto\": the largest overlap aimed at, fraction of the smaller radius",
        "stretch_target": "kt = \"auto\": the largest tangential stretch aimed at, fraction of the smaller radius",
        "kn_min": "an adapted stiffness starts here (kn = \"auto\"; an adapted kt at kn_min/2)",
        "kn_max": "an adapted stiffness stops rising here",
    }

    def __init__(self, kn: float | str = 2000.0, kt: float | str = "0.5kn",
                 contact_relaxation_time: float | str = 1e-3,
                 contact_relaxation_time_tan: float | str = -1.0,
                 stretch_transport: str = "project", overlap_target: float = 0.05,
                 stretch_target: float = 0.05, kn_min: float | str = 1000.0,
                 kn_max: float | str = 1e7) -> None:
        if stretch_transport not in ("project", "rotate"):
            raise ConfigError(f"stretch_transport must be 'project' (LF_DEM) or 'rotate', got {stretch_transport!r}")
        self.stretch_transport = stretch_transport
        self.kn = kn
        self.kt = kt
        self.contact_relaxation_time = contact_relaxation_time
        self.contact_relaxation_time_tan = contact_relaxation_time_tan
        self.auto_kn, self.auto_kt = kn == "auto", kt == "auto"
        if not self.auto_kn:
            parse_quantity(kn, "kn")
        if not self.auto_kt:
            parse_quantity(kt, "kt")
        self.overlap_target = target_fraction("overlap_target", overlap_target)
        self.stretch_target = target_fraction("stretch_target", stretch_target)
        self.kn_min, self.kn_max = kn_min, kn_max
        parse_quantity(kn_min, "kn_min")
        parse_quantity(kn_max, "kn_max")
        parse_quantity(contact_relaxation_time, "contact_relaxation_time")
        parse_quantity(contact_relaxation_time_tan, "contact_relaxation_time_tan")
        # internal values, set by bind()
        self.kn_i = self.kt_i = self.cn = self.ct = 0.0
        #: dashpot relaxation times in internal units (None: the dashpot does not follow k)
        self.tau_n: float | None = None
        self.tau_t: float | None = None

    def bind(self, sim: "Simulation") -> None:
        u = sim.units
        k_lo = _positive("kn_min", u.force(*parse_quantity(self.kn_min, "kn_min")))
        k_hi = _positive("kn_max", u.force(*parse_quantity(self.kn_max, "kn_max")))
        if (self.auto_kn or self.auto_kt) and not k_lo < k_hi:
            raise ConfigError(f"[contact] kn = \"auto\" needs kn_min < kn_max, got kn_min = {self.kn_min!r}, "
                              f"kn_max = {self.kn_max!r}")
        if self.auto_kt and not self.frictional:
            raise ConfigError(f"[contact] kt = \"auto\": the {self.name!r} contact (mu = 0) has no tangential "
                              "spring to adapt; give kt a value or drop it")
        #: the bound of an adapted stiffness (internal force units)
        self.k_max_i = k_hi
        #: largest overlap and stretch fractions after the previous step (the stiffening gate)
        self.last_overlap = self.last_stretch = 0.0
        if self.auto_kn:
            self.kn_i = k_lo
        else:
            v, s = parse_quantity(self.kn, "kn")
            self.kn_i = _positive("kn", u.force(v, s))
        #: kt/kn when kt is given relative to kn (it then follows an adapted kn)
        self.kt_ratio: float | None = None
        if self.auto_kt:
            # from kn_min/2 also beside a fixed kn (docs/physics.md): a kt that starts at kn/2 and
            # only stiffens could never be softer than the fixed spring it replaces
            self.kt_i = 0.5 * k_lo
        else:
            v, s = parse_quantity(self.kt, "kt")
            self.kt_ratio = v if s == "kn" else None
            self.kt_i = _positive("kt", v * self.kn_i if s == "kn" else u.force(v, s))
        tn_v, tn_s = parse_quantity(self.contact_relaxation_time, "contact_relaxation_time")
        tt_v, tt_s = parse_quantity(self.contact_relaxation_time_tan, "contact_relaxation_time_tan")
        hp = sim.hydro
        delta = hp.delta
        self.tau_n = self.tau_t = None
        if tn_v > 0:
            self.tau_n = u.time(tn_v, tn_s)
            self.cn = 4.0 * self.kn_i * self.tau_n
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
            self.tau_t = u.time(tt_v, tt_s)
            self.ct = 6.0 * self.kt_i * self.tau_t
        else:
            self.ct = math.log(1.0 / delta) if delta < 1 else 0.0

    def normal_force(self, state, pairs) -> np.ndarray:
        """The linear spring f_n = k_n ā² |ξ| (spec §5.1), a numba kernel."""
        fn = np.empty(len(pairs))
        K.linear_normal_force(pairs.i, pairs.j, pairs.xi, state.radius, self.kn_i, fn)
        return fn

    def after_step(self, sim: "Simulation") -> None:
        """kn/kt = "auto": stiffen after a step whose largest overlap (stretch) exceeded the
        target, over the strain |γ̇| Δt of that step (:func:`shearnet.contact.stiffness.stiffened`)."""
        if not (self.auto_kn or self.auto_kt):
            return
        dgamma = abs(sim.step_rate) * sim.state.dt
        kn, kt = self.kn_i, self.kt_i
        if self.auto_kn:
            m = sim.max_overlap_fraction()
            kn = stiffened(kn, m, self.last_overlap, self.overlap_target, dgamma, self.k_max_i)
            self.last_overlap = m
            if self.kt_ratio is not None:
                kt = self.kt_ratio * kn
        if self.auto_kt:
            m = max_stretch_fraction(sim.pairs, sim.state.radius)
            kt = stiffened(kt, m, self.last_stretch, self.stretch_target, dgamma, self.k_max_i)
            self.last_stretch = m
        if kn != self.kn_i or kt != self.kt_i:
            self.set_stiffness(kn=kn, kt=kt)

    def checkpoint_scalars(self) -> dict[str, float]:
        out = super().checkpoint_scalars()
        if self.auto_kn or self.auto_kt:  # the gate of the stiffening (contact/stiffness.py)
            out.update(last_overlap=self.last_overlap, last_stretch=self.last_stretch)
        return out

    def restore_scalars(self, scalars) -> None:
        # a checkpoint of a fixed-kn run has none: the gate starts open, as at the start of a run
        self.last_overlap = float(scalars.get("last_overlap", 0.0))
        self.last_stretch = float(scalars.get("last_stretch", 0.0))
        super().restore_scalars(scalars)

    def stiffness_changed(self) -> None:
        """A dashpot given by a relaxation time follows the stiffness (c_n = 4 k_n τ,
        c_t = 6 k_t τ_t); one taken from the lubrication (1/δ, ln 1/δ) does not. A ``kt``
        given relative to kn (``"0.5kn"``) does not follow a later ``set_stiffness(kn=…)``
        (under ``kn = "auto"`` it does: :meth:`after_step` sets both)."""
        if self.tau_n is not None:
            self.cn = 4.0 * self.kn_i * self.tau_n
        if self.tau_t is not None:
            self.ct = 6.0 * self.kt_i * self.tau_t


class FrictionlessContact(SpringContact):
    """μ = 0: normal spring and dashpot only; every contact is in state 1."""

    name = "frictionless"


class CoulombContact(SpringContact):
    """Coulomb friction |F_t| ≤ μ f_n with static/dynamic μ (LF_DEM friction_model 1),
    optionally with rolling resistance |F_r| ≤ μ_r f_n (spec §5.5; ``mu_rolling > 0``,
    ``kr > 0``). μ = 0 is a frictionless contact; use ``"frictionless"`` to skip the
    tangential machinery entirely."""

    name = "coulomb"
    needs = frozenset({"contacts", "dashpot", "tangential"})
    param_names = SpringContact.param_names + ("mu", "mu_dynamic", "mu_rolling", "kr")
    param_units = {**SpringContact.param_units, "kr": "force"}
    param_docs = {**SpringContact.param_docs,
                  "mu": "static friction coefficient μ, |F_t| ≤ μ f_n (0: frictionless)",
                  "mu_dynamic": "sliding friction coefficient (< 0: equal to mu)",
                  "mu_rolling": "rolling friction coefficient μ_r, |F_r| ≤ μ_r f_n (0: no rolling resistance)",
                  "kr": "rolling spring stiffness (with mu_rolling > 0)"}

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
        self._bound = FrictionBound.none()  # the Coulomb bound, set by bind()
        if self.mu_rolling > 0:
            self.needs = self.needs | {"rolling"}

    @property
    def frictional(self) -> bool:
        return self.mu != 0

    def bind(self, sim) -> None:
        super().bind(sim)
        self._bound = (FrictionBound.none() if self.mu == 0 else
                       FrictionBound.coulomb(self.mu, self.mu if self.mu_dynamic < 0 else self.mu_dynamic))
        #: kr/kn when kr is given relative to kn (it then follows kn = "auto", as kt does)
        self.kr_ratio: float | None = None
        if self.mu_rolling > 0:
            v, s = parse_quantity(self.kr, "kr")
            self.kr_ratio = v if s == "kn" else None
            self.kr_i = _positive("kr", v * self.kn_i if s == "kn" else sim.units.force(v, s))

    def stiffness_changed(self) -> None:
        super().stiffness_changed()
        if self.auto_kn and self.mu_rolling > 0 and self.kr_ratio is not None:
            self.kr_i = self.kr_ratio * self.kn_i

    def friction_bound(self, state, pairs, fn) -> FrictionBound:
        return self._bound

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


class CriticalLoadContact(SpringContact):
    """Critical-load model: frictionless below F_CL, Coulomb above (spec §5.4).

    ``clm_bound = "shifted"`` (LF_DEM) bounds |F_t| by μ(f_n − F_CL); ``"plain"`` by μ f_n.
    ``critical_load`` is F_CL in the run's force units (1 when the run is in ``cl`` units).
    """

    name = "critical_load"
    needs = frozenset({"contacts", "dashpot", "tangential"})
    param_names = SpringContact.param_names + ("mu", "critical_load", "clm_bound")
    param_units = {**SpringContact.param_units, "critical_load": "force"}
    param_docs = {**SpringContact.param_docs,
                  "mu": "friction coefficient above the critical load (0: frictionless)",
                  "critical_load": "F_CL: a contact is frictionless below this normal force, Coulomb above it",
                  "clm_bound": '|F_t| ≤ μ(f_n − F_CL) ("shifted", LF_DEM) or ≤ μ f_n ("plain"); one of '
                               '`"shifted"`, `"plain"`'}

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
        self.fcl_i = 0.0  # F_CL in internal units, set by bind()
        self._bound = FrictionBound.none()  # the critical-load bound, set by bind()

    @property
    def frictional(self) -> bool:
        return self.mu != 0

    def bind(self, sim) -> None:
        super().bind(sim)
        v, s = parse_quantity(self.critical_load, "critical_load")
        self.fcl_i = _positive("critical_load", sim.units.force(v, s))  # bare: the run's unit
        self._bound = FrictionBound.critical_load(self.mu, self.fcl_i, shifted=self.clm_bound == "shifted")

    def friction_bound(self, state, pairs, fn) -> FrictionBound:
        return self._bound

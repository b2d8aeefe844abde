"""Numba kernels of the contact model (spec §5).

Contact states (LF_DEM codes): 0 no contact, 1 frictionless contact, 2 frictional
sticking, 3 frictional sliding. Friction laws: 0 none (μ = 0), 1 Coulomb (static/dynamic
μ), 2 critical load (friction only above F_CL, bound μ(f_n − F_CL) or μ f_n), 3 critical
load with μ = ∞, 4 a per-pair bound given by the contact model
(:class:`shearnet.interfaces.FrictionBound`).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..hydro.resistance import pair_rows
from ..threads import kernel

LAW_NONE, LAW_COULOMB, LAW_CRITICAL_LOAD, LAW_CRITICAL_LOAD_INF, LAW_LIMIT = 0, 1, 2, 3, 4


def _stretch_pairs(pi, pj, nvec, dvec, state, radius, vel, rate, dt, xt_old, xt, vslip_out):
    """Per pair: v_slip (into ``vslip_out``, 0 outside contacts) and ξ_t = ξ_t^old + v_slip dt."""
    w = 0.5 * rate
    for p in prange(pi.shape[0]):
        if state[p] == 0:
            vslip_out[p] = 0.0
            continue
        i, j = pi[p], pj[p]
        n = nvec[p]
        ai, aj = radius[i], radius[j]
        # Ω_i a_i + Ω_j a_j (total angular velocities)
        wx = ai * vel[i, 3] + aj * vel[j, 3]
        wy = ai * (vel[i, 4] + w) + aj * (vel[j, 4] + w)
        wz = ai * vel[i, 5] + aj * vel[j, 5]
        cx = wy * n[2] - wz * n[1]
        cy = wz * n[0] - wx * n[2]
        cz = wx * n[1] - wy * n[0]
        vx = vel[j, 0] - vel[i, 0] + rate * dvec[p, 2] - cx
        vy = vel[j, 1] - vel[i, 1] - cy
        vz = vel[j, 2] - vel[i, 2] - cz
        vn = vx * n[0] + vy * n[1] + vz * n[2]
        vx -= vn * n[0]
        vy -= vn * n[1]
        vz -= vn * n[2]
        xt[p, 0] = xt_old[p, 0] + vx * dt
        xt[p, 1] = xt_old[p, 1] + vy * dt
        xt[p, 2] = xt_old[p, 2] + vz * dt
        vslip_out[p] = np.sqrt(vx * vx + vy * vy + vz * vz)


_stretch_pairs_k = kernel(_stretch_pairs)


def increment_stretch(pi, pj, nvec, dvec, state, radius, vel, rate, dt, xt_old, xt, vslip_out):
    """ξ_t = ξ_t^old + v_slip dt with the *current* (pre-move) geometry (spec §5.2).

    ``vel`` are non-affine velocities (N, 6); the affine relative velocity of j's image
    is rate·d_z e_x and Ω∞ = (0, rate/2, 0). Only pairs already in contact accumulate.
    Returns max |v_slip| over every active contact, state ≥ 1 — LF_DEM's step rule,
    System::updateInteractions (0 outside contacts).
    """
    _stretch_pairs_k(pi, pj, nvec, dvec, state, radius, vel, float(rate), float(dt), xt_old, xt, vslip_out)
    return float(vslip_out.max()) if len(vslip_out) else 0.0


@njit(cache=True)
def linear_normal_force(pi, pj, xi, radius, kn, fn_out):
    """The linear spring f_n = kn ā² |ξ| for ξ ≤ 0, 0 otherwise (spec §5.1), in place."""
    for p in range(pi.shape[0]):
        if xi[p] > 0.0:
            fn_out[p] = 0.0
            continue
        abar = 0.5 * (radius[pi[p]] + radius[pj[p]])
        fn_out[p] = -kn * abar * abar * xi[p]


@njit(cache=True)
def friction_law(pi, pj, nvec, xi, state, radius, xt, fn, fn_out, kt, kt_pair, law, mu_s, mu_d, fcl, shifted,
                 limit):
    """Contact on/off, projection of ξ_t, normal load and the friction law, in place.

    Spec §5.1–§5.4: contact iff ξ ≤ 0 (new contacts start with ξ_t = 0); ξ_t projected on
    the new tangent plane; f_n = ``fn`` (the model's normal law) stored in ``fn_out``;
    F_t = k_t ξ_t with k_t = ``kt_pair[p]``, or kt ā when ``kt_pair`` is empty; the bound of
    ``law`` (Coulomb, critical load shifted or plain, or the per-pair ``limit``, negative:
    frictionless); sliding rescales the stored stretch so |F_t| equals the bound.
    """
    n_slide = 0
    per_pair_kt = kt_pair.shape[0] > 0
    for p in range(pi.shape[0]):
        i, j = pi[p], pj[p]
        abar = 0.5 * (radius[i] + radius[j])
        if xi[p] > 0.0:
            state[p] = 0
            fn_out[p] = 0.0
            xt[p, 0] = 0.0
            xt[p, 1] = 0.0
            xt[p, 2] = 0.0
            continue
        was = state[p]
        if was == 0:
            xt[p, 0] = 0.0
            xt[p, 1] = 0.0
            xt[p, 2] = 0.0
        n = nvec[p]
        dot = xt[p, 0] * n[0] + xt[p, 1] * n[1] + xt[p, 2] * n[2]
        for c in range(3):
            xt[p, c] -= dot * n[c]
        f = fn[p]
        fn_out[p] = f
        frictionless = law == LAW_NONE
        if law == LAW_LIMIT:
            frictionless = limit[p] < 0.0
        elif law == LAW_CRITICAL_LOAD or law == LAW_CRITICAL_LOAD_INF:
            frictionless = f < fcl
        if frictionless:
            state[p] = 1
            xt[p, 0] = 0.0
            xt[p, 1] = 0.0
            xt[p, 2] = 0.0
            continue
        if law == LAW_CRITICAL_LOAD_INF:
            state[p] = 2
            continue
        if law == LAW_LIMIT:
            bound = limit[p]
            slide_to = bound
        elif law == LAW_CRITICAL_LOAD:
            bound = mu_s * (f - fcl) if shifted else mu_s * f
            slide_to = bound
        else:
            if was == 0 or was == 1:
                was = 2
            bound = mu_s * f if was == 2 else mu_d * f
            slide_to = mu_d * f
        k = kt_pair[p] if per_pair_kt else kt * abar
        ft = k * np.sqrt(xt[p, 0] ** 2 + xt[p, 1] ** 2 + xt[p, 2] ** 2)
        if ft > bound:
            state[p] = 3
            n_slide += 1
            scale = slide_to / ft if ft > 0.0 else 0.0
            for c in range(3):
                xt[p, c] *= scale
        else:
            state[p] = 2
    return n_slide


@njit(cache=True)
def spring_forces(pi, pj, nvec, state, radius, fn, xt, kt, kt_pair):
    """Spring force −f_n n + F_t on i and torques of every contact (spec §5.1–§5.2, §5.6);
    F_t = k_t ξ_t for frictional contacts, k_t = ``kt_pair[p]`` or kt ā."""
    m = pi.shape[0]
    f = np.zeros((m, 3))
    ti = np.zeros((m, 3))
    tj = np.zeros((m, 3))
    per_pair_kt = kt_pair.shape[0] > 0
    for p in range(m):
        if state[p] == 0:
            continue
        i, j = pi[p], pj[p]
        ai, aj = radius[i], radius[j]
        abar = 0.5 * (ai + aj)
        n = nvec[p]
        fnorm = -fn[p]
        ft = np.zeros(3)
        if state[p] >= 2:
            k = kt_pair[p] if per_pair_kt else kt * abar
            for c in range(3):
                ft[c] = k * xt[p, c]
        for c in range(3):
            f[p, c] = fnorm * n[c] + ft[c]
        cx = n[1] * ft[2] - n[2] * ft[1]
        cy = n[2] * ft[0] - n[0] * ft[2]
        cz = n[0] * ft[1] - n[1] * ft[0]
        ti[p, 0], ti[p, 1], ti[p, 2] = ai * cx, ai * cy, ai * cz
        tj[p, 0], tj[p, 1], tj[p, 2] = aj * cx, aj * cy, aj * cz
    return f, ti, tj


@njit(cache=True)
def repulsion_forces(pi, pj, nvec, r, radius, amplitude, length, max_length):
    """Screened electrostatic repulsion f_R = F_R a* exp(−h/λ), saturated at contact (spec §6)."""
    m = pi.shape[0]
    f = np.zeros((m, 3))
    for p in range(m):
        i, j = pi[p], pj[p]
        ai, aj = radius[i], radius[j]
        astar = ai * aj / (ai + aj)
        h = r[p] - ai - aj
        mag = amplitude * astar * (np.exp(-h / length) if h > 0.0 else 1.0)
        if max_length > 0.0:
            mag *= 0.5 * (1.0 + np.tanh((max_length - h) / 1e-3))
        for c in range(3):
            f[p, c] = -mag * nvec[p, c]
    return f


def _scatter_rows(pi, rstart, rpair, force_i, torque_i, torque_j, out):
    for k in prange(out.shape[0]):
        for e in range(rstart[k], rstart[k + 1]):
            p = rpair[e]
            if pi[p] == k:
                for a in range(3):
                    out[k, a] += force_i[p, a]
                for a in range(3):
                    out[k, 3 + a] += torque_i[p, a]
            else:
                for a in range(3):
                    out[k, a] += -force_i[p, a]
                for a in range(3):
                    out[k, 3 + a] += torque_j[p, a]


_scatter_rows_k = kernel(_scatter_rows)


def scatter(pi, pj, force_i, torque_i, torque_j, out, rows=None):
    """Add pair forces to the per-particle (N, 6) force/torque vector: F_j = −F_i; each
    particle's terms in pair order (as :func:`~shearnet.hydro.resistance.gather_add`, without
    copying the pairs' arrays into (P, 6) rows). ``rows``: ``pair_rows(N, pi, pj)``, if the
    caller has it (it is the same for every force model of a step)."""
    rstart, _, rpair = pair_rows(out.shape[0], pi, pj) if rows is None else rows
    _scatter_rows_k(pi, rstart, rpair, np.ascontiguousarray(force_i, np.float64),
                    np.ascontiguousarray(torque_i, np.float64), np.ascontiguousarray(torque_j, np.float64), out)


@njit(cache=True)
def rotate_stretch(n_old, n_new, state, xt):
    """Rotate ξ_t with the rotation taking n_old to n_new (length preserved).

    The textbook alternative to LF_DEM's projection (spec §5.2, §13); Rodrigues' formula.
    """
    for p in range(xt.shape[0]):
        if state[p] == 0:
            continue
        a, b = n_old[p], n_new[p]
        kx = a[1] * b[2] - a[2] * b[1]
        ky = a[2] * b[0] - a[0] * b[2]
        kz = a[0] * b[1] - a[1] * b[0]
        c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        if 1.0 + c < 1e-12:
            continue
        v0, v1, v2 = xt[p, 0], xt[p, 1], xt[p, 2]
        # v' = v c + (k × v) + k (k·v) / (1 + c)
        kv = kx * v0 + ky * v1 + kz * v2
        cx = ky * v2 - kz * v1
        cy = kz * v0 - kx * v2
        cz = kx * v1 - ky * v0
        f = kv / (1.0 + c)
        xt[p, 0] = v0 * c + cx + kx * f
        xt[p, 1] = v1 * c + cy + ky * f
        xt[p, 2] = v2 * c + cz + kz * f


@njit(cache=True)
def increment_rolling(pi, pj, nvec, state, radius, vel, dt, xr_old, xr):
    """ξ_r = ξ_r^old + 2 a* (Ω_j − Ω_i) × n dt for frictional contacts (spec §5.5).

    Ω∞ cancels in the difference, so non-affine angular velocities suffice.
    """
    for p in range(pi.shape[0]):
        if state[p] < 2:
            continue
        i, j = pi[p], pj[p]
        ai, aj = radius[i], radius[j]
        astar = ai * aj / (ai + aj)
        n = nvec[p]
        wx = vel[j, 3] - vel[i, 3]
        wy = vel[j, 4] - vel[i, 4]
        wz = vel[j, 5] - vel[i, 5]
        xr[p, 0] = xr_old[p, 0] + 2.0 * astar * (wy * n[2] - wz * n[1]) * dt
        xr[p, 1] = xr_old[p, 1] + 2.0 * astar * (wz * n[0] - wx * n[2]) * dt
        xr[p, 2] = xr_old[p, 2] + 2.0 * astar * (wx * n[1] - wy * n[0]) * dt


@njit(cache=True)
def rolling_law(pi, pj, state, radius, xr, fn, kr, mu_r):
    """Cap |F_r| = kr ā |ξ_r| at μ_r f_n by rescaling ξ_r; zero outside frictional contacts.
    Returns the number of rolling-sliding contacts."""
    n_slip = 0
    for p in range(pi.shape[0]):
        if state[p] < 2:
            xr[p, 0] = 0.0
            xr[p, 1] = 0.0
            xr[p, 2] = 0.0
            continue
        abar = 0.5 * (radius[pi[p]] + radius[pj[p]])
        f = kr * abar * np.sqrt(xr[p, 0] ** 2 + xr[p, 1] ** 2 + xr[p, 2] ** 2)
        lim = mu_r * fn[p]
        if f > lim:
            n_slip += 1
            sc = lim / f
            xr[p, 0] *= sc
            xr[p, 1] *= sc
            xr[p, 2] *= sc
    return n_slip


@njit(cache=True)
def add_rolling_torques(pi, pj, nvec, state, radius, xr, kr, ti, tj):
    """T_i += a_i n × F_r, T_j −= a_j n × F_r with F_r = kr ā ξ_r (no net force)."""
    for p in range(pi.shape[0]):
        if state[p] < 2:
            continue
        ai, aj = radius[pi[p]], radius[pj[p]]
        abar = 0.5 * (ai + aj)
        n = nvec[p]
        fx, fy, fz = kr * abar * xr[p, 0], kr * abar * xr[p, 1], kr * abar * xr[p, 2]
        cx = n[1] * fz - n[2] * fy
        cy = n[2] * fx - n[0] * fz
        cz = n[0] * fy - n[1] * fx
        ti[p, 0] += ai * cx
        ti[p, 1] += ai * cy
        ti[p, 2] += ai * cz
        tj[p, 0] -= aj * cx
        tj[p, 1] -= aj * cy
        tj[p, 2] -= aj * cz

"""Pair lubrication functions of LF-DEM (spec §4.3).

Leading singular terms of the Jeffrey–Onishi (1984) / Jeffrey (1992) resistance functions,
regularised by δ on the *reduced* gap ξ = h/ā:

    L_X(ξ) = 1/(ξ + δ),   L_Y(ξ) = ln(1/(ξ + δ)) if ξ + δ < 1 else 0.

``prefactors(a_i, a_j)`` returns the dimensional coefficients (internal units, multiples of
6πη0 a^n) of the nine functions XA, YA, YB, YC, XG, YG, YH, XM, YM for the four index pairs
(ii, ij, ji, jj), i.e. the table of spec §4.3 *without* the L_X / L_Y factor.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# function indices into the (9, 4) prefactor table
XA, YA, YB, YC, XG, YG, YH, XM, YM = range(9)
II, IJ, JI, JJ = range(4)
#: which functions carry L_X (True) or L_Y (False)
IS_X = np.array([True, False, False, False, True, False, False, True, False])
NAMES = ("XA", "YA", "YB", "YC", "XG", "YG", "YH", "XM", "YM")


@njit(cache=True, inline="always")
def _g(b: float):
    """Leading coefficients g(β) of spec §4.3 for size ratio β = a_j/a_i."""
    b1 = 1.0 + b
    b1_2 = b1 * b1
    b1_3 = b1_2 * b1
    g1_xa = 2.0 * b * b / b1_3
    g2_ya = (4.0 / 15.0) * b * (2.0 + b + 2.0 * b * b) / b1_3
    g2_yb = -(1.0 / 5.0) * b * (4.0 + b) / b1_2
    g2_yc = (2.0 / 5.0) * b / b1
    g4_yc = (4.0 / 5.0) * b * b / (b1_2 * b1_2)
    g1_xg = 3.0 * b * b / b1_3
    g2_yg = (1.0 / 10.0) * b * (4.0 - b + 7.0 * b * b) / b1_3
    g2_yh = (1.0 / 10.0) * b * (2.0 - b) / b1_2
    g5_yh = (1.0 / 20.0) * b * b * (1.0 + 7.0 * b) / b1_2
    g1_xm = (6.0 / 5.0) * b * b / b1_3
    g4_xm = (6.0 / 5.0) * b * b * b / b1_3
    g2_ym = (6.0 / 25.0) * b * (1.0 - b + 4.0 * b * b) / b1_3
    g5_ym = (3.0 / 50.0) * b * b * (7.0 - 10.0 * b + 7.0 * b * b) / b1_3
    return (g1_xa, g2_ya, g2_yb, g2_yc, g4_yc, g1_xg, g2_yg, g2_yh, g5_yh, g1_xm, g4_xm, g2_ym, g5_ym)


@njit(cache=True)
def prefactors(ai: float, aj: float) -> np.ndarray:
    """(9, 4) table of spec §4.3: rows XA..YM, columns ii, ij, ji, jj (no L factor)."""
    t = np.empty((9, 4))
    prefactors_into(ai, aj, t)
    return t


@njit(cache=True, inline="always")
def prefactors_into(ai: float, aj: float, t: np.ndarray) -> None:
    """:func:`prefactors` written into ``t`` (hot loops reuse one table: no allocation per pair)."""
    b = aj / ai
    gi = _g(b)
    gj = _g(1.0 / b)
    ro = ai + aj
    ai2 = ai * ai
    aj2 = aj * aj
    ai3 = ai2 * ai
    aj3 = aj2 * aj
    # XA
    t[XA, II] = ai * gi[0]
    t[XA, IJ] = -ai * gi[0]
    t[XA, JI] = -ai * gi[0]
    t[XA, JJ] = aj * gj[0]
    # YA
    t[YA, II] = ai * gi[1]
    t[YA, IJ] = -ai * gi[1]
    t[YA, JI] = -ai * gi[1]
    t[YA, JJ] = aj * gj[1]
    # YB
    t[YB, II] = (2.0 / 3.0) * ai2 * gi[2]
    t[YB, IJ] = -(2.0 / 3.0) * ai2 * gi[2]
    t[YB, JI] = (2.0 / 3.0) * aj2 * gj[2]
    t[YB, JJ] = -(2.0 / 3.0) * aj2 * gj[2]
    # YC
    t[YC, II] = (4.0 / 3.0) * ai3 * gi[3]
    t[YC, IJ] = (ro * ro * ro / 6.0) * gi[4]
    t[YC, JI] = t[YC, IJ]
    t[YC, JJ] = (4.0 / 3.0) * aj3 * gj[3]
    # XG
    t[XG, II] = (2.0 / 3.0) * ai2 * gi[5]
    t[XG, IJ] = -(2.0 / 3.0) * ai2 * gi[5]
    t[XG, JI] = (2.0 / 3.0) * aj2 * gj[5]
    t[XG, JJ] = -(2.0 / 3.0) * aj2 * gj[5]
    # YG
    t[YG, II] = (2.0 / 3.0) * ai2 * gi[6]
    t[YG, IJ] = -(2.0 / 3.0) * ai2 * gi[6]
    t[YG, JI] = (2.0 / 3.0) * aj2 * gj[6]
    t[YG, JJ] = -(2.0 / 3.0) * aj2 * gj[6]
    # YH
    t[YH, II] = (4.0 / 3.0) * ai3 * gi[7]
    t[YH, IJ] = (4.0 / 3.0) * ai3 * gi[8]
    t[YH, JI] = (4.0 / 3.0) * aj3 * gj[8]
    t[YH, JJ] = (4.0 / 3.0) * aj3 * gj[7]
    # XM
    t[XM, II] = (10.0 / 9.0) * ai3 * gi[9]
    t[XM, IJ] = (10.0 / 9.0) * ai3 * gi[10]
    t[XM, JI] = t[XM, IJ]
    t[XM, JJ] = (10.0 / 9.0) * aj3 * gj[9]
    # YM
    t[YM, II] = (10.0 / 9.0) * ai3 * gi[11]
    t[YM, IJ] = (10.0 / 9.0) * ai3 * gi[12]
    t[YM, JI] = t[YM, IJ]
    t[YM, JJ] = (10.0 / 9.0) * aj3 * gj[11]


#: ordered radius pairs a pair loop remembers (a bidisperse suspension has four)
PREFACTOR_SLOTS = 4


@njit(cache=True, inline="always")
def prefactor_table():
    """An empty radius-pair table for :func:`prefactors_cached`, one per pair loop: (keys, tables,
    slots used)."""
    return (np.empty((PREFACTOR_SLOTS, 2)), np.empty((PREFACTOR_SLOTS, 9, 4)), np.zeros(1, np.int64))


@njit(cache=True, inline="always")
def prefactors_cached(ai: float, aj: float, keys: np.ndarray, tabs: np.ndarray, used: np.ndarray,
                      t: np.ndarray) -> None:
    """:func:`prefactors_into` through a table of the radius pairs already seen by this loop
    (``keys`` (S, 2), ``tabs`` (S, 9, 4), ``used`` (1,) slots filled): the prefactors depend on the
    two radii alone, so a bidisperse pair loop computes four tables instead of one per pair.
    The same arithmetic produces each table, so results are bit-identical; a radius pair beyond
    the S slots (polydisperse) is computed as before."""
    for c in range(used[0]):
        if keys[c, 0] == ai and keys[c, 1] == aj:
            for f in range(9):
                for e in range(4):
                    t[f, e] = tabs[c, f, e]
            return
    prefactors_into(ai, aj, t)
    c = used[0]
    if c < keys.shape[0]:
        keys[c, 0] = ai
        keys[c, 1] = aj
        for f in range(9):
            for e in range(4):
                tabs[c, f, e] = t[f, e]
        used[0] = c + 1


@njit(cache=True, inline="always")
def singular_factors(xi: float, delta: float):
    """(L_X, L_Y) of spec §4.3."""
    s = xi + delta
    lx = 1.0 / s
    ly = np.log(1.0 / s) if s < 1.0 else 0.0
    return lx, ly

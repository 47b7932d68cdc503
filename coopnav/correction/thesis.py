"""The thesis's own per-configuration two-point equations (Eqs. 15-23), for reference.

:mod:`coopnav.correction.two_point` replaces these branches with one circle
intersection; this module keeps the printed method so tests can show the two
agree on all six TP layouts (Figs. 37-42), and so the printed sign of Eq. 23
can be shown wrong against a simulation with known truth.

Two errata are corrected here, both settled by the geometry of the figures:

* Eq. 23 as printed is ``CF = est - triangulated``; the MATLAB
  (``correctionFactor = LVPosInGlobalFrameRelToTP2 - LVIntendedPosRelToTP2``)
  uses ``triangulated - est``, the sign that makes Eq. 24 correct.
* Eq. 20 as printed repeats Eq. 18 (the baseline's angle from east). Eq. 21
  writes ``[N E] = [x y] R``, which only puts TP1 on the x-axis if the angle is
  measured from north, as in the equivalent Ch. III pair (Eqs. 9-10).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from coopnav.errors import GeometryError
from coopnav.frames import ArrayLike, FloatArray
from coopnav.validate import point_text

Branch = Literal["eq19", "eq21"]

#: The rotation each layout figure uses (Sec. IV.F.4.b): Eqs. 18-19 when the LV
#: lies counter-clockwise of the TP2->TP1 baseline on a north-up chart,
#: Eqs. 20-21 when it lies clockwise of it.
FIGURE_BRANCH: dict[int, Branch] = {
    37: "eq19",
    40: "eq19",
    41: "eq19",
    38: "eq21",
    39: "eq21",
    42: "eq21",
}


def thesis_two_point_correction(
    d1: ArrayLike,
    d2: ArrayLike,
    r1: float,
    r2: float,
    figure: int,
    *,
    printed_sign: bool = False,
) -> FloatArray:
    """The correction by the thesis's equations for the layout of ``figure``.

    Args:
        d1: TP1 position relative to the LV (Eq. 14), ``(north, east)``.
        d2: TP2 position relative to the LV.
        r1: Horizontal range at TP1.
        r2: Horizontal range at TP2.
        figure: The layout's figure number, 37 to 42.
        printed_sign: Use Eq. 23 as printed (``est - triangulated``) instead of
            the MATLAB sign.

    Returns:
        The correction ``(north, east)``.

    Raises:
        GeometryError: If the figure is unknown, the TPs coincide, or the
            circles do not intersect (Eq. 17 has no real root).
    """
    if figure not in FIGURE_BRANCH:
        raise GeometryError(f"figure={figure}: the thesis's two-point layouts are Figs. 37-42")
    tp1 = np.asarray(d1, dtype=np.float64)
    tp2 = np.asarray(d2, dtype=np.float64)
    baseline = math.hypot(*(tp2 - tp1))  # Eq. 15
    if baseline == 0.0:
        raise GeometryError(f"TP1 {point_text(tp1)} and TP2 {point_text(tp2)} coincide")
    x = (r2 * r2 + baseline * baseline - r1 * r1) / (2.0 * baseline)  # Eq. 16
    y_sq = r2 * r2 - x * x
    if y_sq < 0.0:
        raise GeometryError(f"ranges {r1:.3f} m and {r2:.3f} m do not intersect over a {baseline:.3f} m baseline")
    y = math.sqrt(y_sq)  # Eq. 17
    dn, de = tp1 - tp2
    if FIGURE_BRANCH[figure] == "eq19":
        theta = math.atan2(dn, de)  # Eq. 18: from east
        east = x * math.cos(theta) - y * math.sin(theta)  # Eq. 19
        north = x * math.sin(theta) + y * math.cos(theta)
    else:
        theta = math.atan2(de, dn)  # Eq. 20, corrected: from north
        north = x * math.cos(theta) - y * math.sin(theta)  # Eq. 21
        east = x * math.sin(theta) + y * math.cos(theta)
    triangulated = np.array([north, east])  # LV relative to TP2
    estimated = -tp2  # Eq. 22: LV_est - TP2_est, with TP2_est = LV_est + d2
    return estimated - triangulated if printed_sign else triangulated - estimated

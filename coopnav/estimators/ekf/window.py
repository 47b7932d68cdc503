"""The EKF's global start and re-checks: the ranges kept, the placement search's verdict, the window fit.

The filter starts from the global method, not from a guess
(:mod:`coopnav.estimators.hypotheses`):

* **Delayed initialisation.** Until ``init.min_ranges`` ranges are in, they are
  buffered and the estimate is the prior (``status="prior"``). Then every rigid
  placement of the LV's track the buffered ranges allow is searched; the
  filter starts at the window's MAP fit from the best one (:func:`fit_window`).
* **Ambiguity.** While another placement stays more probable than
  ``init.ambiguity_probability`` (a straight run's mirror image), the estimate
  says ``"ambiguous"`` and its covariance adds the spread of the plausible
  placements about the best (:meth:`~coopnav.estimators.placement.Initialisation.spread`).
* **Re-checks.** Every ``init.recheck_every`` ranges, and whenever
  ``gate.lockout`` ranges in a row were rejected, the newest
  ``init.window_ranges`` ranges are looked at again. A state whose robust cost
  on them is within the chi-square(n) bound at ``1 - ambiguity_probability``
  fits them: no search (:func:`~coopnav.estimators.placement.fits`), the plausible placements of the last
  search are only re-weighed on the new ranges (:func:`reweighed`). Otherwise
  the search runs again about the current state, and the filter restarts from
  its best placement over the window only if that placement is better against
  everything the filter knows: it beats the state's cost on the window by more
  than the chi-square(3) quantile (times the window's variance factor), *and*
  it moves the correction by more than the state's covariance and its own
  allow (:func:`distinct`; a placement inside the state's uncertainty is the
  same branch, and a restart would only throw the history away). A lock-out
  with no better placement is an overconfident covariance in the right basin:
  the filter restarts from its own state with the prior's covariance over the
  window.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import chdtri

from coopnav.estimators.inputs import RangeObs
from coopnav.estimators.placement import Initialisation, RangeWindow, posterior_weights, range_cost
from coopnav.frames import FloatArray
from coopnav.messages import RangeMeasurement
from coopnav.models.drift import compose_rigid, range_from_theta
from coopnav.models.robust import CAUCHY_K, cauchy

#: Unknowns of a rigid placement (shift, rotation): the re-check's chi-square degrees of freedom.
PLACEMENT_DOF = 3
#: Gauss-Newton steps of a window's fit, and the damping beyond which no step lowers its cost.
_FIT_STEPS = 30
_MAX_DAMPING = 1e8


@dataclass(slots=True)
class Seen:
    """A processed range, kept for the global search and for replays."""

    rng: RangeMeasurement
    obs: RangeObs
    g: FloatArray  # c = g @ x at its time
    sigma: float
    accepted: bool = False


@dataclass(frozen=True, slots=True)
class Check:
    """The newest global search: its placements are rigid motions of the track corrected by ``x``."""

    found: Initialisation
    x: FloatArray


def window_of(items: Sequence[Seen], x: FloatArray, pivot: FloatArray | None) -> RangeWindow:
    """The ranges with the LV's DR corrected by the state ``x`` (the pivot: their mean, if not given)."""
    lv = np.array([[s.obs.lv.north, s.obs.lv.east] for s in items]) + np.array([s.g @ x for s in items])
    fv = np.array([[s.obs.fv.north, s.obs.fv.east] for s in items])
    r = np.array([s.obs.horizontal_m for s in items])
    sig = np.array([s.sigma for s in items])
    return RangeWindow(fv, lv, lv.mean(axis=0) if pivot is None else pivot, r, sig)


def moved_state(
    drift: bool, x: FloatArray, found: Initialisation, items: Sequence[Seen], lv_origin: FloatArray
) -> FloatArray:
    """The state with the corrected LV track moved by the best placement.

    Args:
        drift: Whether the state is the drift model's ``(o, theta)`` (else the offset ``c``).
        x: The state the window was corrected by.
        found: The search's result.
        items: The window's ranges.
        lv_origin: The LV's DR origin.
    """
    best = found.best
    if drift:
        return compose_rigid(x, best.shift, best.rotation, best.origin, lv_origin)
    first = items[0]
    lv = np.array([first.obs.lv.north, first.obs.lv.east])
    return np.asarray(x + best.correction(lv + first.g @ x))


@dataclass(frozen=True, slots=True)
class Stacked:
    """A window's ranges as arrays, to predict them all at once (``c = g @ x`` at each)."""

    d: FloatArray  # FV minus LV DR position, (n, 2)
    g: FloatArray  # (n, 2, dim)
    dz: FloatArray  # (n,)
    z: FloatArray  # the measured slant ranges, (n,)
    sigma: FloatArray  # (n,)

    @classmethod
    def of(cls, items: Sequence[Seen]) -> Stacked:
        """The ranges' arrays."""
        return cls(
            np.array([s.obs.d for s in items], dtype=np.float64).reshape(-1, 2),
            np.array([s.g for s in items], dtype=np.float64),
            np.array([s.obs.dz_m for s in items], dtype=np.float64),
            np.array([s.obs.range_m for s in items], dtype=np.float64),
            np.array([s.sigma for s in items], dtype=np.float64),
        )

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each range's prediction ``h(x)`` and Jacobian, ``(n,)`` and ``(n, dim)``: the filter's own range model."""
        pred = range_from_theta(x, self.d, self.g, self.dz)
        return np.asarray(pred.range_m, dtype=np.float64), np.asarray(pred.d_a, dtype=np.float64)


def fit_window(
    x: FloatArray, items: Sequence[Seen], prior_cov: FloatArray, prior_mean: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The window's MAP state from ``x``: damped Gauss-Newton on the Cauchy range cost and the prior.

    At a (re)start the prior is the filter's own (zero mean, ``prior_cov``), so a start
    anywhere on a placement's orbit of the unobservable gauge ends at the prior's most
    probable orientation; the horizon (:mod:`.horizon`) passes its anchor instead.

    Returns:
        The state, its covariance (the inverse information, Cauchy-weighted) and each
        range's whitened residual.
    """
    info0 = np.linalg.inv(prior_cov)
    mean = np.zeros_like(x) if prior_mean is None else np.asarray(prior_mean, dtype=np.float64)
    stacked = Stacked.of(items)
    sig = stacked.sigma
    k = CAUCHY_K

    def parts(xx: FloatArray) -> tuple[FloatArray, FloatArray]:
        pred, jac = stacked.predict(xx)
        return (stacked.z - pred) / sig, jac / sig[:, None]

    def cost(res: FloatArray, xx: FloatArray) -> float:
        dx = xx - mean
        return float(np.sum(cauchy(res, k)[0]) + dx @ info0 @ dx)

    res, jac = parts(x)
    c, lam = cost(res, x), 1e-3
    for _ in range(_FIT_STEPS):
        w = cauchy(res, k)[1]
        info = (jac * w[:, None]).T @ jac + info0
        grad = (jac * w[:, None]).T @ res - info0 @ (x - mean)
        while lam < _MAX_DAMPING:
            trial = x + np.linalg.solve(info + lam * np.diag(np.diag(info)), grad)
            t_res, t_jac = parts(trial)
            t_c = cost(t_res, trial)
            if np.isfinite(t_c) and t_c <= c:
                break
            lam *= 10.0
        else:
            break
        done = c - t_c <= 1e-9 * max(c, 1.0)
        x, res, jac, c, lam = trial, t_res, t_jac, t_c, max(lam / 10.0, 1e-9)
        if done:
            break
    w = cauchy(res, k)[1]
    info = (jac * w[:, None]).T @ jac + info0
    return x, np.asarray(np.linalg.inv(info), dtype=np.float64), res


def reweighed(check: Check, items: Sequence[Seen]) -> Check:
    """The last search's placements re-weighed by their robust cost on the newest ranges (no search).

    Each placement moves the track corrected by the state the search was made about,
    so the window is corrected by that state; weights follow the cost differences
    scaled by the search's variance factor, as :func:`~coopnav.estimators.hypotheses.initialise`'s.
    """
    window = window_of(items, check.x, None)
    found = check.found
    costs = np.array([range_cost(window, h.correction(window.lv)) for h in found.hypotheses])
    return Check(dataclasses.replace(found, weights=posterior_weights(costs, found.variance_factor)), check.x)


def distinct(found: Initialisation, window: RangeWindow, correction_cov: FloatArray, probability: float) -> bool:
    """Whether the best placement moves the newest range's correction beyond both uncertainties.

    The move at the window's newest LV position, against the state's correction
    covariance there plus the placement's own: beyond the chi-square(2) quantile at
    ``1 - probability`` it is another branch, within it the state's own.
    """
    lv = window.lv[-1]
    move = found.best.correction(lv)
    both = np.asarray(correction_cov, dtype=np.float64) + found.best.correction_covariance(lv)
    return float(move @ np.linalg.solve(both, move)) > float(chdtri(2, probability))

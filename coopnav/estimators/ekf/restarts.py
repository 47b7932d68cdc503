"""The EKF's global search and (re)starts: when the filter starts, re-checks, and restarts from what.

:class:`Restarts` holds the filter's side of :mod:`.window`'s policy (the delayed
start, the re-checks, the restart at a window's MAP fit, the range sigma the checks'
windows call for); :class:`~coopnav.estimators.ekf.filter.EkfEstimator` inherits it.
Its attributes are the filter's, declared here so each side is type-checked.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import deque
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.special import chdtri

from coopnav.estimators.ekf import model
from coopnav.estimators.ekf.adaptive import RangeNoise, window_factor
from coopnav.estimators.ekf.config import EkfConfig, prior_covariance
from coopnav.estimators.ekf.consistency import NisMonitor
from coopnav.estimators.ekf.horizon import Horizon
from coopnav.estimators.ekf.window import (
    PLACEMENT_DOF,
    Check,
    Seen,
    distinct,
    fit_window,
    moved_state,
    reweighed,
    window_of,
)
from coopnav.estimators.hypotheses import initialise
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.placement import Initialisation, RangeWindow, fits, range_cost
from coopnav.frames import FloatArray
from coopnav.messages import RangeMeasurement, RelativeEstimate

# The package's name: its users (and their log filters) know the filter as ``coopnav.estimators.ekf``.
_LOG = logging.getLogger("coopnav.estimators.ekf")


class Restarts:
    """The global start, the re-checks and the restarts of :class:`~coopnav.estimators.ekf.filter.EkfEstimator`."""

    config: EkfConfig
    inputs: RelativeInputs
    _ekf: Any  # filterpy's ExtendedKalmanFilter
    _gate: float
    _t_last: float | None
    _seen: deque[Seen]
    _nis: NisMonitor
    _range_noise: RangeNoise
    _horizon: Horizon
    _check: Check | None
    _gauge: FloatArray | None
    _since_check: int
    _consecutive_rejections: int
    accepted: int
    rejected: int
    reinflated: int
    reinitialised: int
    rechecks: int
    checks_passed: int
    nonfinite: int
    rejected_ranges: list[RangeMeasurement]
    history: list[RelativeEstimate]

    if TYPE_CHECKING:
        # The filter's own methods the (re)starts call: declared for the type checker only.
        @property
        def state(self) -> FloatArray:
            """A copy of the filter state."""

        @property
        def range_sigma_factor(self) -> float:
            """The factor on the stated range sigma the ranges call for."""

        def _sigma(self, rng: RangeMeasurement) -> float: ...
        def _correction_map(self, t: float) -> FloatArray: ...
        def _gauge_at(self, x: FloatArray) -> FloatArray | None: ...
        def _reject(self, seen: Seen, why: str) -> None: ...
        def estimate(self, t: float | None = None) -> RelativeEstimate:
            """The correction at ``t`` and how far to trust it (:func:`.report.estimate`)."""

    def _adapt(self, items: Sequence[Seen], window: RangeWindow) -> bool:
        """Re-decide the range sigma factor on a check's window (its LV positions placed); re-sigma the kept ranges."""
        if not self.config.adapt_range_noise:
            return False
        stated = np.array([self.config.ranges.sigma(s.rng.sigma_m) for s in items])
        if self._range_noise.decide(window_factor(window, stated, self._gate), len(items)):
            _LOG.info("range sigma now %.2f times the stated one (the newest %d ranges' spread)",
                      self.range_sigma_factor, len(items))  # fmt: skip
            for kept in self._seen:
                kept.sigma = self._sigma(kept.rng)
            return True
        return False

    def _lv_origin(self) -> FloatArray:
        o = self.inputs.lv.origin
        return np.array([o.north, o.east])

    def _start(self) -> None:
        """The delayed start: the best placement of the buffered ranges about the LV's DR origin."""
        items, x = list(self._seen), self.state
        _, found = self._search(items, x, self._lv_origin())
        self._since_check = 0
        self._check = Check(found, x)
        self._restart(moved_state(self.config.model == "drift", x, found, items, self._lv_origin()), items,
                      initial=True)  # fmt: skip

    def _search(
        self, items: Sequence[Seen], x: FloatArray, pivot: FloatArray | None
    ) -> tuple[RangeWindow, Initialisation]:
        """The window at ``x`` and its placement search; again if the best placement changed the range sigma."""
        window = window_of(items, x, pivot)
        found = initialise(window, self.config.prior, self.config.init)
        placed = dataclasses.replace(window, lv=window.lv + found.best.correction(window.lv))
        if self._adapt(items, placed):
            window = window_of(items, x, pivot)
            found = initialise(window, self.config.prior, self.config.init)
        return window, found

    def _recheck(self, *, locked: bool) -> None:
        """Look at the newest ranges again; search, restart or keep the filter by the verdict (:mod:`.window`)."""
        cfg, p = self.config, self.config.init.ambiguity_probability
        items, x = list(self._seen), self.state
        window = window_of(items, x, None)
        self._since_check = 0
        fit = fits(window, p)
        if fit and not locked:
            self.checks_passed += 1
            self._adapt(items, window)
            if self._check is not None and self._check.found.alternatives(p):
                self._check = reweighed(self._check, items)
            return
        self.rechecks += 1
        window, found = self._search(items, x, None)
        fit = fits(window, p)
        self._check = Check(found, x)
        gain = range_cost(window, np.zeros_like(window.lv)) - range_cost(window, found.best.correction(window.lv))
        threshold = float(chdtri(PLACEMENT_DOF, p)) * found.variance_factor
        g = self._correction_map(items[-1].obs.t)
        if not fit and gain > threshold and distinct(found, window, g @ self._ekf.P @ g.T, p):
            _LOG.warning("t=%.1f s: a placement fits the newest %d ranges better than the filter's state by %.1f "
                         "(> %.1f): re-initialising from it", items[-1].obs.t, len(items), gain, threshold)  # fmt: skip
            self.reinitialised += 1
            self._restart(moved_state(cfg.model == "drift", x, found, items, self._lv_origin()), items, initial=False)
        elif locked:
            _LOG.warning("t=%.1f s: %d ranges rejected in a row and no better placement: restarting from the "
                         "state with the prior's covariance over the newest %d ranges",
                         items[-1].obs.t, self._consecutive_rejections, len(items))  # fmt: skip
            self.reinflated += 1
            self._restart(x, items, initial=False)
        self._consecutive_rejections = 0

    def _restart(self, x: FloatArray, items: Sequence[Seen], *, initial: bool) -> None:
        """Start the filter at the window's MAP from ``x``; each range in it is accepted by the gate or not.

        The state and covariance are the batch fit of the prior and the window's
        ranges (each used once; an EKF replay from the prior's covariance would
        wander along the ranges' poorly seen directions). A range whose residual
        there fails the gate counts as rejected.
        """
        if not np.all(np.isfinite(x)):
            self.nonfinite += 1
            _LOG.warning("the placement gave a non-finite state; keeping the filter as it is (counted)")
            return
        fitted, cov, res = fit_window(np.array(x, dtype=np.float64), items, prior_covariance(self.config))
        if not (np.all(np.isfinite(fitted)) and np.all(np.isfinite(cov))):
            self.nonfinite += 1
            _LOG.warning("the window's fit is not finite; keeping the filter as it is (counted)")
            return
        used = [s for s in items if s.accepted]
        self.accepted -= len(used)
        if used:
            del self.history[-len(used) :]
        dropped = {id(s.rng) for s in items if not s.accepted} if not initial else set()
        self.rejected -= len(dropped)
        self.rejected_ranges = [r for r in self.rejected_ranges if id(r) not in dropped]
        self._ekf.x, self._ekf.P = fitted, 0.5 * (cov + cov.T)
        self._t_last = max(s.obs.t for s in items)
        self._consecutive_rejections = 0
        self._nis.clear()
        self._gauge = self._gauge_at(fitted)
        for s, r in zip(items, res, strict=True):
            self._nis.add(float(r * r))
            if r * r <= self._gate:
                s.accepted = True
                self.accepted += 1
                self._consecutive_rejections = 0
                self.history.append(self.estimate(s.obs.t))
            else:
                self._reject(s, f"residual {r:.1f} sigma at the window's fit")
        # The prior the window's fit started from anchors the horizon, with the ranges it accepted.
        self._horizon.reset(np.zeros_like(fitted), prior_covariance(self.config), model.start_time(self.inputs),
                            [s for s in items if s.accepted])  # fmt: skip

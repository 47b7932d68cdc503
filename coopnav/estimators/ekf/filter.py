"""The pair EKF itself: the stream, the gated update, (re)starts and the estimate.

Each range predicts the slant range (:mod:`.model`) and is chi-square gated on
its normalised innovation before an iterated EKF update
(:func:`~coopnav.estimators.ekf.model.iterated_update`; every range, from the
first: the global start of :mod:`.window` makes the linearisation sound), or,
with ``horizon_ranges``, a refit of the newest accepted ranges together at the
newest estimate (:mod:`.horizon`).
filterpy's filter holds the state and predicts it. The
filter is causal: a range older than one already used is still used, at the
current state, and counted in ``late_ranges``. A NaN or infinity never enters
the state: such an update is undone and counted in ``nonfinite``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections import deque
from collections.abc import Sequence

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.special import chdtri

from coopnav.estimators.ekf import model
from coopnav.estimators.ekf.adaptive import RangeNoise, window_factor
from coopnav.estimators.ekf.config import EkfConfig, HxFunction, prior_covariance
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
from coopnav.estimators.inputs import RangeObs, RelativeInputs
from coopnav.estimators.placement import Initialisation, RangeWindow, fits, range_cost
from coopnav.estimators.ring import RingRadii, ring_widened
from coopnav.frames import FloatArray
from coopnav.messages import EstimateStatus, Message, RangeMeasurement, RelativeEstimate

# The package's name: its users (and their log filters) know the filter as ``coopnav.estimators.ekf``.
_LOG = logging.getLogger("coopnav.estimators.ekf")


class EkfEstimator:
    """The EKF relative estimator (a :class:`~coopnav.estimators.inputs.Estimator`).

    Attributes:
        config: Its settings.
        inputs: The DR tracks and ranges received.
        accepted: Ranges used in an update (as of their newest replay).
        rejected: Ranges the innovation gate rejected.
        rejected_ranges: Those ranges, in processing order.
        late_ranges: Ranges older than one already processed (used late, at the current state).
        reinitialised: Restarts from a better placement found by a re-check.
        reinflated: Lock-outs with no better placement: restarts from the own state with the prior's covariance.
        rechecks: Global searches after the first.
        checks_passed: Re-checks that found the state fitting the window, so searched nothing.
        nonfinite: Updates undone because they would have put a NaN or infinity in the state.
        history: The estimate after each accepted range, at its time.
    """

    def __init__(self, config: EkfConfig | None = None) -> None:
        """Start at the prior.

        Args:
            config: Settings (defaults if omitted).
        """
        self.config = config if config is not None else EkfConfig()
        self.smoothed = False
        self.inputs = RelativeInputs(self.config.pair)
        n = self.config.state_dim
        self._ekf = ExtendedKalmanFilter(dim_x=n, dim_z=1)
        # A 1-D state: filterpy's K @ y then stays (n,) instead of broadcasting to (n, n).
        self._ekf.x = np.zeros(n)
        self._ekf.P = prior_covariance(self.config)
        self._ekf.F = np.eye(n)
        self._gate = self.config.gate.threshold
        self._t_last: float | None = None
        self._seen: deque[Seen] = deque(maxlen=self.config.init.window_ranges)
        self._nis = NisMonitor()
        self._range_noise = RangeNoise()
        self._horizon = Horizon(max(self.config.horizon_ranges, 1))
        self._radii = RingRadii()
        self._check: Check | None = None
        self._gauge: FloatArray | None = None  # the drift model's unobservable direction, fixed at each start
        self._since_check = 0
        self.accepted = self.rejected = self.reinflated = self.reinitialised = 0
        self.rechecks = self.checks_passed = self.nonfinite = self.late_ranges = 0
        self._consecutive_rejections = 0
        self.rejected_ranges: list[RangeMeasurement] = []
        self.history: list[RelativeEstimate] = []

    @property
    def state(self) -> FloatArray:
        """A copy of the filter state (``c`` or ``(o, theta)``)."""
        return np.array(self._ekf.x, dtype=np.float64)

    @property
    def state_covariance(self) -> FloatArray:
        """A copy of the state covariance, as of the last processed range."""
        return np.array(self._ekf.P, dtype=np.float64)

    @property
    def range_sigma_factor(self) -> float:
        """The factor on the stated range sigma the ranges call for (:mod:`.adaptive`; 1 when not adapting)."""
        return math.sqrt(self._range_noise.factor)

    @property
    def ranges_used(self) -> int:
        """Ranges used in an update (those the gate let through)."""
        return self.accepted

    @property
    def pending(self) -> int:
        """Ranges waiting for the FV's DR to reach their time."""
        return len(self.inputs.pending)

    @property
    def initialised(self) -> bool:
        """Whether the global search has placed the LV's track (``init.min_ranges`` ranges in)."""
        return self._check is not None

    @property
    def ambiguous(self) -> bool:
        """Whether the newest global search left another placement plausible."""
        p = self.config.init.ambiguity_probability
        return self._check is not None and bool(self._check.found.alternatives(p))

    def add(self, msg: Message) -> bool:
        """Take one message; process every range the FV's DR now covers, in time order.

        Args:
            msg: Any record (those not about the pair are counted in ``inputs.ignored``).

        Returns:
            Whether it is used.
        """
        used = self.inputs.add(msg)
        for rng in self.inputs.take_ready():
            self._process(rng)
        return used

    def finalize(self) -> None:
        """Nothing to do: a filter's estimate is final at each range."""

    def _correction_map(self, t: float) -> FloatArray:
        return model.correction_map(self.config, self.inputs, t)

    def _noise(self, t0: float, t1: float) -> FloatArray:
        return model.process_noise(self.config, self.inputs, t0, t1)

    def _gauge_at(self, x: FloatArray) -> FloatArray | None:
        return model.unit_gauge(self.config, self.inputs, x)

    def measurement_model(self, obs: RangeObs) -> tuple[HxFunction, HxFunction]:
        """The range function ``h(x)`` (shape ``(1,)``) and its Jacobian (``(1, n)``) for one range.

        These are exactly the functions handed to filterpy's update.

        Args:
            obs: The range with both DR poses at its time.

        Returns:
            ``(hx, jacobian)``.
        """
        return model.measurement_model(self.config, self._correction_map(obs.t), obs)

    # --- the stream ---------------------------------------------------------------------------

    def _process(self, rng: RangeMeasurement) -> None:
        """Buffer a range until the first placement; afterwards gate and use it, then re-check if due."""
        obs = self.inputs.observation(rng)
        seen = Seen(rng, obs, self._correction_map(obs.t), self._sigma(rng))
        self._seen.append(seen)
        self._radii.add(obs.t, obs.horizontal_m)
        if self._check is None:
            if len(self._seen) >= self.config.init.min_ranges:
                self._start()
            return
        self._step(seen, replay=False)
        self._since_check += 1
        locked = self._consecutive_rejections >= self.config.gate.lockout
        if locked or self._since_check >= self.config.init.recheck_every:
            self._recheck(locked=locked)

    def _step(self, seen: Seen, *, replay: bool) -> None:
        """Predict to the range's time, gate it, and update with it."""
        obs = seen.obs
        if self._t_last is not None and obs.t < self._t_last:
            if not replay:
                if self.late_ranges == 0:
                    _LOG.warning("range at t=%.3f s arrived after one at t=%.3f s was used; used late (counted)",
                                 obs.t, self._t_last)  # fmt: skip
                self.late_ranges += 1
        else:
            t0 = model.start_time(self.inputs) if self._t_last is None else self._t_last
            if obs.t > t0:
                self._ekf.Q = model.process_noise(self.config, self.inputs, t0, obs.t)
                self._ekf.predict()
            self._t_last = obs.t
        hx, jacobian = self.measurement_model(obs)
        x, p = self._ekf.x.copy(), self._ekf.P.copy()
        h = jacobian(x)
        innovation = obs.range_m - float(hx(x)[0])
        s = float((h @ p @ h.T)[0, 0]) + seen.sigma**2
        nis = innovation * innovation / s
        self._nis.add(nis)
        if not nis <= self._gate:  # also a NaN
            self._reject(seen, f"innovation {innovation:.3f} m, NIS {nis:.1f} > {self._gate:.1f}")
            return
        if self.config.horizon_ranges:
            # The window's ranges relinearised together at the newest estimate (:mod:`.horizon`).
            self._ekf.x, self._ekf.P = self._horizon.update(seen, x, self._noise, self._gauge_at)
        else:
            # Iterated, and observability-constrained: the update never moves the state along the gauge it
            # cannot see (linearised at changing states, the EKF would otherwise gain information there).
            self._ekf.x, self._ekf.P = model.iterated_update(x, p, obs.range_m, seen.sigma**2, hx, jacobian,
                                                             self._gauge)  # fmt: skip
        if not (np.all(np.isfinite(self._ekf.x)) and np.all(np.isfinite(self._ekf.P))):
            self._ekf.x, self._ekf.P = x, p
            self.nonfinite += 1
            _LOG.warning("range at t=%.3f s would have made the state non-finite; undone (counted)", obs.t)
            self._reject(seen, "non-finite update")
            return
        seen.accepted = True
        self.accepted += 1
        self._consecutive_rejections = 0
        self.history.append(self.estimate(obs.t))

    def _sigma(self, rng: RangeMeasurement) -> float:
        """A range's sigma: the stated one times the factor the ranges call for (:mod:`.adaptive`)."""
        return self.config.ranges.sigma(rng.sigma_m) * self.range_sigma_factor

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

    def _reject(self, seen: Seen, why: str) -> None:
        seen.accepted = False
        self._consecutive_rejections += 1
        self.rejected += 1
        self.rejected_ranges.append(seen.rng)
        _LOG.debug("range at t=%.3f s rejected: %s", seen.obs.t, why)

    # --- the global search and (re)starts --------------------------------------------------------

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

    # --- the estimate -----------------------------------------------------------------------------

    def _status(self) -> tuple[EstimateStatus, float]:
        """The estimate's status and the factor its covariance is scaled by."""
        if self._check is None:
            return "prior", 1.0
        scale = self._nis.inconsistent_scale()
        if scale is not None:
            return "inconsistent", scale
        return ("ambiguous" if self.ambiguous else "ok"), 1.0

    def _spread(self, t: float) -> FloatArray:
        """The plausible placements' spread about the best's at ``t`` (2x2; zero before any)."""
        check = self._check
        if check is None or not len(self.inputs.lv):
            return np.zeros((2, 2))
        lv = self.inputs.lv.at(t)
        q = np.array([lv.north, lv.east]) + self._correction_map(t) @ check.x
        return check.found.spread(q, self.config.init.ambiguity_probability, own=False)

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t``, ``c = G x`` with covariance ``G P G^T``, and how far to trust it.

        The state is propagated forward from the last processed range (its
        process noise added) but never smoothed back: asked for an earlier
        time, the drift model maps its current state through ``G(t)`` and
        the offset model returns its current ``c``. Before the first placement
        this is the prior (``status="prior"``): ``c = 0`` and a covariance that
        grows with the distance. While the placement is ambiguous the spread of
        the plausible ones is added; when the innovations are inconsistent the
        covariance is scaled by the noise they show. The drift model's state
        covariance first loses what it claims along the state's own gauge beyond
        the prior's information there (:func:`.model.gauge_floored`): the filter's
        updates are projected off the gauge of its (re)start, which has turned
        since, so older linearisations had put information along the current one
        (on the robustness subset the final NEES was 12-301 per group, the error
        along the ring). The state, and so every gain, is the filter's own; only the
        reported covariance is floored. A covariance too long for
        the range ring is widened across it and the estimate is ambiguous
        (:mod:`.consistency`).

        Args:
            t: Time (default: the last processed range's, else the newest FV DR time).

        Returns:
            The estimate.
        """
        t_ref = self._t_last if self._t_last is not None else model.start_time(self.inputs)
        if t is None:
            t = self._t_last if self._t_last is not None else (self.inputs.fv.last_t if len(self.inputs.fv) else t_ref)
        g = self._correction_map(t)
        own = self._ekf.P + model.process_noise(self.config, self.inputs, t_ref, t)
        c = g @ self._ekf.x
        status, scale = self._status()
        p, gauge = own, (self._gauge_at(self._ekf.x) if status != "prior" else None)
        if gauge is not None:
            # No more known along the state's own gauge than the prior says (:func:`.model.gauge_floored`).
            p = model.gauge_floored(own, gauge, model.gauge_information(self.config, self.inputs, self._ekf.x, t))
        spread = self._spread(t) if status == "ambiguous" else np.zeros((2, 2))
        cov = scale * (g @ p @ g.T) + spread
        if status != "prior":
            cov, bent = ring_widened(cov, self._radii.at(t))
            if not bent and p is not own:
                # The floor adds along the ring's tangent, but the filter's own covariance lies along its
                # (re)start's, a few degrees off: the sum is wider across the ring than either, which must
                # not clear the flag the filter's own earns (a straight run's mirror, NEES 22 unflagged).
                bent = ring_widened(scale * (g @ own @ g.T) + spread, self._radii.at(t))[1]
            status = "ambiguous" if bent and status == "ok" else status
        cov = 0.5 * (cov + cov.T)
        return RelativeEstimate(
            float(t), float(c[0]), float(c[1]),
            (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1])), status,
        )  # fmt: skip

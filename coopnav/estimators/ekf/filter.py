"""The pair EKF itself: the stream and the gated update.

Each range predicts the slant range (:mod:`.model`) and is chi-square gated on
its normalised innovation before an iterated EKF update
(:func:`~coopnav.estimators.ekf.model.iterated_update`; every range, from the
first: the global start of :mod:`.window` makes the linearisation sound), or,
with ``horizon_ranges``, a refit of the newest accepted ranges together at the
newest estimate (:mod:`.horizon`).
filterpy's filter holds the state and predicts it. The
filter is causal: a range older than one already used is still used, at the
current state, and counted in ``late_ranges``. A NaN or infinity never enters
the state: such an update is undone and counted in ``nonfinite``. The global
search and the (re)starts are in :mod:`.restarts`, the reported estimate in :mod:`.report`.
"""

from __future__ import annotations

import logging
import math
from collections import deque

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from coopnav.estimators.ekf import model, report
from coopnav.estimators.ekf.adaptive import RangeNoise
from coopnav.estimators.ekf.config import EkfConfig, HxFunction, prior_covariance
from coopnav.estimators.ekf.consistency import NisMonitor
from coopnav.estimators.ekf.horizon import Horizon
from coopnav.estimators.ekf.restarts import Restarts
from coopnav.estimators.ekf.window import Check, Seen
from coopnav.estimators.inputs import RangeObs, RelativeInputs
from coopnav.estimators.ring import RingRadii
from coopnav.frames import FloatArray
from coopnav.messages import Message, RangeMeasurement, RelativeEstimate

# The package's name: its users (and their log filters) know the filter as ``coopnav.estimators.ekf``.
_LOG = logging.getLogger("coopnav.estimators.ekf")


class EkfEstimator(Restarts):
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

    def _reject(self, seen: Seen, why: str) -> None:
        seen.accepted = False
        self._consecutive_rejections += 1
        self.rejected += 1
        self.rejected_ranges.append(seen.rng)
        _LOG.debug("range at t=%.3f s rejected: %s", seen.obs.t, why)

    # --- the estimate -----------------------------------------------------------------------------

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t``, ``c = G x`` with covariance ``G P G^T``, and how far to trust it (:mod:`.report`).

        Args:
            t: Time (default: the last processed range's, else the newest FV DR time).

        Returns:
            The estimate.
        """
        return report.estimate(self.config, self.inputs, self._ekf.x, self._ekf.P, self._t_last, self._check,
                               self._nis, self._radii, t)  # fmt: skip

"""An extended Kalman filter of the LV-FV relative correction, on filterpy.

Two state models, chosen by :attr:`EkfConfig.model`:

``"offset"``
    The state is the correction ``c = e_LV - e_FV`` itself (north, east), a
    random walk whose one-sigma grows by ``offset_rate_percent_dt`` percent of
    the DR distance both vehicles travel between updates: the classic "DR
    error is a percentage of distance travelled" specification.
``"drift"``
    The state is ``theta = (a_L, b_L, a_F, b_F)`` of :mod:`coopnav.models.drift`
    (each vehicle's compass bias and speed scale error), so ``c(t) = M(t) theta``
    with ``M`` built from the DR displacements. The DR origins (each track's
    first sample or status report) are taken as truth, which is how the
    simulator starts; a tiny random walk on ``theta`` tracks slowly varying biases.

Each range predicts the slant range with the shared pure functions
(:func:`~coopnav.models.slant_range`, :func:`~coopnav.models.drift.range_from_theta`)
and is chi-square gated on its normalised innovation before filterpy's update.
The filter is causal: a range older than one already used is still used, at
the current state, and counted in ``late_ranges``. Like any gated EKF it can
lock out: ranges claimed far more precise than the linearisation error of a
still-wrong state make it overconfident, and then every later range is
rejected. After ``gate.lockout`` rejections in a row it gives the covariance
back the prior's uncertainty and gates again (counted in ``reinflated``).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.inputs import RangeObs, RelativeInputs
from coopnav.estimators.parts import Gate, RangeModel
from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import Message, RangeMeasurement, RelativeEstimate
from coopnav.models import slant_range
from coopnav.models.drift import DriftPrior, drift_matrix, range_from_theta

_LOG = logging.getLogger(__name__)

Model = Literal["offset", "drift"]
_STATE_DIM: dict[str, int] = {"offset": 2, "drift": 4}
_PERCENT = 100.0

HxFunction = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True, slots=True)
class EkfConfig:
    """Settings of the EKF.

    Attributes:
        pair: The two vehicles.
        model: ``"offset"`` (state ``c``) or ``"drift"`` (state ``theta``).
        prior: Prior DR error: ``origin_sigma_m`` for the offset model,
            ``theta_sigma`` for the drift model.
        ranges: The range model (its ``sigma_m``; this filter has no bias or scale state).
        gate: The innovation gate.
        offset_rate_percent_dt: Offset model: growth of the correction's one-sigma
            per axis, in percent of the DR distance both vehicles travel between
            updates (variance increment ``(rate / 100 * distance)^2``).
        drift_walk_per_sqrt_s: Drift model: random walk of each ``theta``
            component (variance increment ``walk^2 * dt``).
    """

    pair: Pair = field(default_factory=Pair)
    model: Model = "drift"
    prior: DriftPrior = field(default_factory=DriftPrior)
    ranges: RangeModel = field(default_factory=RangeModel)
    gate: Gate = field(default_factory=Gate)
    offset_rate_percent_dt: float = 3.0
    drift_walk_per_sqrt_s: float = 1e-6

    def __post_init__(self) -> None:
        if self.model not in _STATE_DIM:
            raise ConfigError(f"model={self.model!r}: choose 'offset' or 'drift'")
        if self.ranges.bias or self.ranges.scale:
            raise ConfigError("ranges.bias/ranges.scale: the pair EKF has no range bias or scale state; "
                              "use a factor graph (fg-*) for them")  # fmt: skip
        validate.non_negative("offset_rate_percent_dt", self.offset_rate_percent_dt, "%")
        validate.non_negative("drift_walk_per_sqrt_s", self.drift_walk_per_sqrt_s, "1/sqrt(s)")


def _displacement(track: DrTrack, t: float) -> tuple[float, float]:
    """A track's DR displacement from its origin at ``t`` (zero for an empty track: no DR yet)."""
    if not len(track):
        return (0.0, 0.0)
    p, o = track.at(t), track.origin
    return (p.north - o.north, p.east - o.east)


class EkfEstimator:
    """The EKF relative estimator (a :class:`~coopnav.estimators.inputs.Estimator`).

    Attributes:
        config: Its settings.
        inputs: The DR tracks and ranges received.
        accepted: Ranges used in an update.
        rejected: Ranges the innovation gate rejected.
        rejected_ranges: Those ranges, in processing order.
        late_ranges: Ranges older than one already processed (used late, at the current state).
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
        n = _STATE_DIM[self.config.model]
        self._ekf = ExtendedKalmanFilter(dim_x=n, dim_z=1)
        # A 1-D state: filterpy's K @ y then stays (n,) instead of broadcasting to (n, n).
        self._ekf.x = np.zeros(n)
        self._ekf.P = self._prior_covariance()
        self._ekf.F = np.eye(n)
        self._gate = self.config.gate.threshold
        self._t_last: float | None = None
        self.accepted = 0
        self.rejected = 0
        self.reinflated = 0
        self._consecutive_rejections = 0
        self.rejected_ranges: list[RangeMeasurement] = []
        self.late_ranges = 0
        self.history: list[RelativeEstimate] = []

    @property
    def state(self) -> FloatArray:
        """A copy of the filter state (``c`` or ``theta``)."""
        return np.array(self._ekf.x, dtype=np.float64)

    @property
    def state_covariance(self) -> FloatArray:
        """A copy of the state covariance, as of the last processed range."""
        return np.array(self._ekf.P, dtype=np.float64)

    @property
    def ranges_used(self) -> int:
        """Ranges used in an update (those the gate let through)."""
        return self.accepted

    @property
    def pending(self) -> int:
        """Ranges waiting for the FV's DR to reach their time."""
        return len(self.inputs.pending)

    def _prior_covariance(self) -> FloatArray:
        prior = self.config.prior
        if self.config.model == "offset":
            return np.eye(2) * prior.origin_sigma_m**2
        return np.diag(np.square(prior.theta_sigma))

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

    def _start_time(self) -> float:
        """When the prior applies: the earliest DR origin (0 before any DR)."""
        origins = [tr.origin.t for tr in (self.inputs.fv, self.inputs.lv) if len(tr)]
        return min(origins) if origins else 0.0

    def _process_noise(self, t0: float, t1: float) -> FloatArray:
        """The state's process noise accumulated between two times (zero if ``t1 <= t0``)."""
        cfg = self.config
        if cfg.model == "offset":
            distance = sum(tr.distance_between(t0, t1) for tr in (self.inputs.fv, self.inputs.lv) if len(tr))
            return np.eye(2) * (cfg.offset_rate_percent_dt / _PERCENT * distance) ** 2
        return np.eye(4) * cfg.drift_walk_per_sqrt_s**2 * max(t1 - t0, 0.0)

    def _correction_map(self, t: float) -> FloatArray:
        """``G(t)`` with ``c(t) = G(t) x``: the identity, or the drift matrix ``M(t)``."""
        if self.config.model == "offset":
            return np.eye(2)
        inputs = self.inputs
        if len(inputs.lv) and len(inputs.fv):
            lv, fv = inputs.displacements(t)
        else:
            lv, fv = _displacement(inputs.lv, t), _displacement(inputs.fv, t)
        return drift_matrix(lv, fv)

    def measurement_model(self, obs: RangeObs) -> tuple[HxFunction, HxFunction]:
        """The range function ``h(x)`` (shape ``(1,)``) and its Jacobian (``(1, n)``) for one range.

        These are exactly the functions handed to filterpy's update.

        Args:
            obs: The range with both DR poses at its time.

        Returns:
            ``(hx, jacobian)``.
        """
        d = np.asarray(obs.d, dtype=np.float64)
        dz = obs.dz_m
        if self.config.model == "offset":

            def hx(x: FloatArray) -> FloatArray:
                return np.atleast_1d(slant_range(d, x, dz).range_m)

            def jacobian(x: FloatArray) -> FloatArray:
                return slant_range(d, x, dz).d_b.reshape(1, -1)

            return hx, jacobian
        m = self._correction_map(obs.t)

        def hx_drift(x: FloatArray) -> FloatArray:
            return np.atleast_1d(range_from_theta(x, d, m, dz).range_m)

        def jacobian_drift(x: FloatArray) -> FloatArray:
            return range_from_theta(x, d, m, dz).d_a.reshape(1, -1)

        return hx_drift, jacobian_drift

    def _process(self, rng: RangeMeasurement) -> None:
        """Predict to the range's time, gate it, and update with it."""
        obs = self.inputs.observation(rng)
        if self._t_last is not None and obs.t < self._t_last:
            if self.late_ranges == 0:
                _LOG.warning("range at t=%.3f s arrived after one at t=%.3f s was used; used late (counted)",
                             obs.t, self._t_last)  # fmt: skip
            self.late_ranges += 1
        else:
            t0 = self._start_time() if self._t_last is None else self._t_last
            if obs.t > t0:
                self._ekf.Q = self._process_noise(t0, obs.t)
                self._ekf.predict()
            self._t_last = obs.t
        hx, jacobian = self.measurement_model(obs)
        sigma = self.config.ranges.sigma(rng.sigma_m)
        x, p = self._ekf.x, self._ekf.P
        h = jacobian(x)
        innovation = obs.range_m - float(hx(x)[0])
        s = float((h @ p @ h.T)[0, 0]) + sigma**2
        nis = innovation * innovation / s
        if self._consecutive_rejections >= self.config.gate.lockout:
            # A filter that rejects every range has become overconfident in a wrong state:
            # give it back the prior's uncertainty and gate again (counted, warned).
            _LOG.warning("t=%.1f s: %d ranges rejected in a row; re-inflating the covariance",
                         obs.t, self._consecutive_rejections)  # fmt: skip
            self._ekf.P = self._ekf.P + self._prior_covariance()
            self._consecutive_rejections = 0
            self.reinflated += 1
            p = self._ekf.P
            s = float((h @ p @ h.T)[0, 0]) + sigma**2
            nis = innovation * innovation / s
        if self.accepted + self.rejected >= self.config.gate.ungated_ranges and nis > self._gate:
            self._consecutive_rejections += 1
            self.rejected += 1
            self.rejected_ranges.append(rng)
            _LOG.debug("range at t=%.3f s rejected: innovation %.3f m, NIS %.1f > %.1f",
                       obs.t, innovation, nis, self._gate)  # fmt: skip
            return
        self._ekf.update(np.array([obs.range_m]), jacobian, hx, R=sigma**2)
        self.accepted += 1
        self._consecutive_rejections = 0
        self.history.append(self.estimate(obs.t))

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t``, ``c = G x`` with covariance ``G P G^T``.

        The state is propagated forward from the last processed range (its
        process noise added) but never smoothed back: asked for an earlier
        time, the drift model maps its current ``theta`` through ``M(t)`` and
        the offset model returns its current ``c``. With no range yet this is
        the prior: ``c = 0`` and a covariance that grows with the distance.

        Args:
            t: Time (default: the last processed range's, else the newest FV DR time).

        Returns:
            The estimate.
        """
        t_ref = self._t_last if self._t_last is not None else self._start_time()
        if t is None:
            t = self._t_last if self._t_last is not None else (self.inputs.fv.last_t if len(self.inputs.fv) else t_ref)
        g = self._correction_map(t)
        p = self._ekf.P + self._process_noise(t_ref, t)
        c = g @ self._ekf.x
        cov = g @ p @ g.T
        cov = 0.5 * (cov + cov.T)
        return RelativeEstimate(
            float(t), float(c[0]), float(c[1]),
            (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1])),
        )  # fmt: skip

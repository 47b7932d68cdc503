"""An extended Kalman filter of the LV-FV relative correction, on filterpy.

Two state models, chosen by :attr:`EkfConfig.model`:

``"offset"``
    The state is the correction ``c = e_LV - e_FV`` itself (north, east), a
    random walk whose one-sigma grows by ``offset_rate_percent_dt`` percent of
    the DR distance both vehicles travel between updates: the classic "DR
    error is a percentage of distance travelled" specification.
``"drift"``
    The state is ``x = (o_n, o_e, a_L, b_L, a_F, b_F)`` of
    :func:`~coopnav.models.drift.offset_drift_matrix`: the correction at the DR
    origins (the unknown initial offset, prior ``DriftPrior.offset_sigma_m``)
    and each vehicle's compass bias and speed scale error, so
    ``c(t) = o + M(t) theta`` with ``M`` built from the DR displacements. A
    random walk of ``theta`` acts on the displacement still to come (``o``
    takes the opposite step), as a slowly varying bias does.

The filter starts from the global method, not from a guess
(:mod:`coopnav.estimators.hypotheses`):

* **Delayed initialisation.** Until ``init.min_ranges`` ranges are in, they are
  buffered and :meth:`EkfEstimator.estimate` is the prior (``status="prior"``).
  Then every rigid placement of the LV's track the buffered ranges allow is
  searched; the filter starts at the best one, with the prior's covariance,
  and replays the buffered ranges through the gated update (each range used
  once: the covariance is the prior plus the ranges, never the ranges twice).
* **Ambiguity.** While another placement stays more probable than
  ``init.ambiguity_probability`` (a straight run's mirror image), the estimate
  says ``"ambiguous"`` and its covariance adds the spread of the plausible
  placements about the best.
* **Re-checks.** Every ``init.recheck_every`` ranges, and whenever
  ``gate.lockout`` ranges in a row were rejected, the search runs again on the
  newest ``init.window_ranges`` ranges, about the current state. If its best
  placement beats the current state's cost on the window by more than the
  chi-square(3) quantile at ``1 - ambiguity_probability`` (times the window's
  variance factor), the filter restarts from it over the window (counted in
  ``reinitialised``, warned). A lock-out with no better placement is an
  overconfident covariance in the right basin: the filter restarts from its own
  state with the prior's covariance over the window (counted in ``reinflated``).
* **Consistency.** A range's normalised innovation squared (NIS) exceeds 1 with
  probability 0.317 when the filter is honest; when more of the newest ranges
  exceed it than a binomial 99 % bound allows, the estimate says
  ``"inconsistent"`` and its covariance is scaled by the window's median NIS
  over chi-square(1)'s median (the range noise the innovations show).

Each range predicts the slant range with the shared pure functions
(:func:`~coopnav.models.slant_range`, :func:`~coopnav.models.drift.range_from_theta`)
and is chi-square gated on its normalised innovation before filterpy's update
(every range, from the first: the global start makes the linearisation sound).
The filter is causal: a range older than one already used is still used, at
the current state, and counted in ``late_ranges``. A NaN or infinity never
enters the state: such an update is undone and counted in ``nonfinite``.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.special import bdtrc, chdtri

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.hypotheses import CAUCHY_K, Initialisation, RangeWindow, initialise, range_cost
from coopnav.estimators.inputs import RangeObs, RelativeInputs
from coopnav.estimators.parts import Gate, InitConfig, RangeModel
from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import EstimateStatus, Message, RangeMeasurement, RelativeEstimate
from coopnav.models import slant_range
from coopnav.models.drift import (
    DriftPrior,
    compose_rigid,
    gauge_direction,
    offset_drift_matrix,
    range_from_theta,
)

_LOG = logging.getLogger(__name__)

Model = Literal["offset", "drift"]
_STATE_DIM: dict[str, int] = {"offset": 2, "drift": 6}
_PERCENT = 100.0
#: Ranges whose NIS the consistency check looks at, and the fewest it decides on.
NIS_WINDOW = 20
_NIS_MIN = 10
#: P(chi2(1) > 1) = erfc(1 / sqrt(2)), and chi-square(1)'s median.
_P_NIS_ABOVE_1 = math.erfc(1.0 / math.sqrt(2.0))
_CHI2_1_MEDIAN = 0.454936423119572
#: The consistency check's false-alarm probability.
_INCONSISTENT_P = 0.01
#: Unknowns of a rigid placement (shift, rotation): the re-check's chi-square degrees of freedom.
_PLACEMENT_DOF = 3
#: Gauss-Newton steps of a window's fit, and the damping beyond which no step lowers its cost.
_FIT_STEPS = 30
_MAX_DAMPING = 1e8

HxFunction = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True, slots=True)
class EkfConfig:
    """Settings of the EKF.

    Attributes:
        pair: The two vehicles.
        model: ``"offset"`` (state ``c``) or ``"drift"`` (state ``(o, theta)``).
        prior: Prior DR error: ``origin_sigma_m`` and ``offset_sigma_m`` (combined) for the
            correction at the origins, ``theta_sigma`` for the drift model's biases.
        ranges: The range model (its ``sigma_m``; this filter has no bias or scale state).
        gate: The innovation gate (``ungated_ranges`` is not used: the global start replaces a warm-up).
        init: The global initialisation, its re-checks and the ambiguity threshold.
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
    init: InitConfig = field(default_factory=InitConfig)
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


@dataclass(slots=True)
class _Seen:
    """A processed range, kept for the global search and for replays."""

    rng: RangeMeasurement
    obs: RangeObs
    g: FloatArray  # c = g @ x at its time
    sigma: float
    accepted: bool = False


@dataclass(frozen=True, slots=True)
class _Check:
    """The newest global search: its placements are rigid motions of the track corrected by ``x``."""

    found: Initialisation
    x: FloatArray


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
        n = _STATE_DIM[self.config.model]
        self._ekf = ExtendedKalmanFilter(dim_x=n, dim_z=1)
        # A 1-D state: filterpy's K @ y then stays (n,) instead of broadcasting to (n, n).
        self._ekf.x = np.zeros(n)
        self._ekf.P = self._prior_covariance()
        self._ekf.F = np.eye(n)
        self._gate = self.config.gate.threshold
        self._t_last: float | None = None
        self._seen: deque[_Seen] = deque(maxlen=self.config.init.window_ranges)
        self._nis: deque[float] = deque(maxlen=NIS_WINDOW)
        self._check: _Check | None = None
        self._gauge: FloatArray | None = None  # the drift model's unobservable direction, fixed at each start
        self._since_check = 0
        self.accepted = 0
        self.rejected = 0
        self.reinflated = 0
        self.reinitialised = 0
        self.rechecks = 0
        self.nonfinite = 0
        self._consecutive_rejections = 0
        self.rejected_ranges: list[RangeMeasurement] = []
        self.late_ranges = 0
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

    def _prior_covariance(self) -> FloatArray:
        prior = self.config.prior
        origin_var = prior.origin_sigma_m**2 + prior.offset_sigma_m**2
        if self.config.model == "offset":
            return np.eye(2) * origin_var
        return np.diag([origin_var, origin_var, *np.square(prior.theta_sigma)])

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
        """The state's process noise accumulated between two times (zero if ``t1 <= t0``).

        Drift model: ``theta`` walks by ``d theta`` and ``o`` by ``-M(t0) d theta``, so the
        correction at ``t0`` is unchanged and only the displacement after it is turned.
        """
        cfg = self.config
        if cfg.model == "offset":
            distance = sum(tr.distance_between(t0, t1) for tr in (self.inputs.fv, self.inputs.lv) if len(tr))
            return np.eye(2) * (cfg.offset_rate_percent_dt / _PERCENT * distance) ** 2
        b = np.vstack([-self._correction_map(t0)[:, 2:], np.eye(4)])
        return np.asarray(b @ b.T) * cfg.drift_walk_per_sqrt_s**2 * max(t1 - t0, 0.0)

    def _correction_map(self, t: float) -> FloatArray:
        """``G(t)`` with ``c(t) = G(t) x``: the identity, or ``[I, M(t)]``."""
        if self.config.model == "offset":
            return np.eye(2)
        inputs = self.inputs
        if len(inputs.lv) and len(inputs.fv):
            lv, fv = inputs.displacements(t)
        else:
            lv, fv = _displacement(inputs.lv, t), _displacement(inputs.fv, t)
        return offset_drift_matrix(lv, fv)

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

    # --- the stream ---------------------------------------------------------------------------

    def _process(self, rng: RangeMeasurement) -> None:
        """Buffer a range until the first placement; afterwards gate and use it, then re-check if due."""
        obs = self.inputs.observation(rng)
        seen = _Seen(rng, obs, self._correction_map(obs.t), self.config.ranges.sigma(rng.sigma_m))
        self._seen.append(seen)
        if self._check is None:
            if len(self._seen) >= self.config.init.min_ranges:
                self._search(first=True)
            return
        self._step(seen, replay=False)
        self._since_check += 1
        locked = self._consecutive_rejections >= self.config.gate.lockout
        if locked or self._since_check >= self.config.init.recheck_every:
            self._search(first=False, locked=locked)

    def _step(self, seen: _Seen, *, replay: bool) -> None:
        """Predict to the range's time, gate it, and update with it."""
        obs = seen.obs
        if self._t_last is not None and obs.t < self._t_last:
            if not replay:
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
        x, p = self._ekf.x.copy(), self._ekf.P.copy()
        h = jacobian(x)
        innovation = obs.range_m - float(hx(x)[0])
        s = float((h @ p @ h.T)[0, 0]) + seen.sigma**2
        nis = innovation * innovation / s
        self._nis.append(nis if math.isfinite(nis) else math.inf)
        if not nis <= self._gate:  # also a NaN
            self._reject(seen, f"innovation {innovation:.3f} m, NIS {nis:.1f} > {self._gate:.1f}")
            return
        gauge = self._gauge
        if gauge is not None:
            # Observability-constrained: the update never moves the state along the gauge it cannot see
            # (linearised at changing states, the EKF would otherwise gain information there).
            h = h - np.outer(h @ gauge, gauge)

            def jacobian_oc(xx: FloatArray) -> FloatArray:
                return h

            self._ekf.update(np.array([obs.range_m]), jacobian_oc, hx, R=seen.sigma**2)
        else:
            self._ekf.update(np.array([obs.range_m]), jacobian, hx, R=seen.sigma**2)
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

    def _reject(self, seen: _Seen, why: str) -> None:
        seen.accepted = False
        self._consecutive_rejections += 1
        self.rejected += 1
        self.rejected_ranges.append(seen.rng)
        _LOG.debug("range at t=%.3f s rejected: %s", seen.obs.t, why)

    # --- the global search ----------------------------------------------------------------------

    def _window(self, items: Sequence[_Seen], x: FloatArray, pivot: FloatArray | None) -> RangeWindow:
        """The ranges with the LV's DR corrected by the state ``x`` (the pivot: their mean, if not given)."""
        lv = np.array([[s.obs.lv.north, s.obs.lv.east] for s in items]) + np.array([s.g @ x for s in items])
        fv = np.array([[s.obs.fv.north, s.obs.fv.east] for s in items])
        r = np.array([s.obs.horizontal_m for s in items])
        sig = np.array([s.sigma for s in items])
        return RangeWindow(fv, lv, lv.mean(axis=0) if pivot is None else pivot, r, sig)

    def _search(self, *, first: bool, locked: bool = False) -> None:
        """Run the global search on the kept ranges; start, restart or keep the filter by its verdict."""
        cfg = self.config
        items = list(self._seen)
        x = self.state
        if first:
            o = self.inputs.lv.origin
            pivot: FloatArray | None = np.array([o.north, o.east])
        else:
            pivot = None
            self.rechecks += 1
        window = self._window(items, x, pivot)
        found = initialise(window, cfg.prior, cfg.init)
        self._since_check = 0
        best = found.best
        if first:
            self._check = _Check(found, x)
            self._restart(self._moved(x, found, items), items, initial=True)
            return
        gain = range_cost(window, np.zeros_like(window.lv)) - range_cost(window, best.correction(window.lv))
        threshold = float(chdtri(_PLACEMENT_DOF, cfg.init.ambiguity_probability)) * found.variance_factor
        self._check = _Check(found, x)
        if gain > threshold:
            _LOG.warning("t=%.1f s: a placement fits the newest %d ranges better than the filter's state by %.1f "
                         "(> %.1f): re-initialising from it", items[-1].obs.t, len(items), gain, threshold)  # fmt: skip
            self.reinitialised += 1
            self._restart(self._moved(x, found, items), items, initial=False)
        elif locked:
            _LOG.warning("t=%.1f s: %d ranges rejected in a row and no better placement: restarting from the "
                         "state with the prior's covariance over the newest %d ranges",
                         items[-1].obs.t, self._consecutive_rejections, len(items))  # fmt: skip
            self.reinflated += 1
            self._restart(x, items, initial=False)
        self._consecutive_rejections = 0

    def _moved(self, x: FloatArray, found: Initialisation, items: Sequence[_Seen]) -> FloatArray:
        """The state with the corrected LV track moved by the best placement."""
        best = found.best
        if self.config.model == "drift":
            o = self.inputs.lv.origin
            return compose_rigid(x, best.shift, best.rotation, best.origin, (o.north, o.east))
        first = items[0]
        lv = np.array([first.obs.lv.north, first.obs.lv.east])
        return np.asarray(x + best.correction(lv + first.g @ x))

    def _origins(self) -> tuple[FloatArray, FloatArray]:
        lo, fo = self.inputs.lv.origin, self.inputs.fv.origin
        return np.array([lo.north, lo.east]), np.array([fo.north, fo.east])

    def _fit(self, x: FloatArray, items: Sequence[_Seen]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The window's MAP state from ``x``: damped Gauss-Newton on the Cauchy range cost and the prior.

        The prior is the filter's own (zero mean, :meth:`_prior_covariance`), so a
        start anywhere on a placement's orbit of the unobservable gauge ends at the
        prior's most probable orientation. Returns the state, its covariance (the
        inverse information, Cauchy-weighted) and each range's whitened residual.
        """
        info0 = np.diag(1.0 / np.diag(self._prior_covariance()))
        sig = np.array([s.sigma for s in items])
        z = np.array([s.obs.range_m for s in items])
        k = CAUCHY_K

        def parts(xx: FloatArray) -> tuple[FloatArray, FloatArray]:
            models = [self.measurement_model(s.obs) for s in items]
            pred = np.array([hx(xx)[0] for hx, _ in models])
            jac = np.vstack([j(xx) for _, j in models])
            return (z - pred) / sig, jac / sig[:, None]

        def cost(res: FloatArray, xx: FloatArray) -> float:
            return float(np.sum(k * k * np.log1p((res / k) ** 2)) + xx @ info0 @ xx)

        res, jac = parts(x)
        c, lam = cost(res, x), 1e-3
        for _ in range(_FIT_STEPS):
            w = 1.0 / (1.0 + (res / k) ** 2)
            info = (jac * w[:, None]).T @ jac + info0
            grad = (jac * w[:, None]).T @ res - info0 @ x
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
        w = 1.0 / (1.0 + (res / k) ** 2)
        info = (jac * w[:, None]).T @ jac + info0
        return x, np.asarray(np.linalg.inv(info), dtype=np.float64), res

    def _restart(self, x: FloatArray, items: Sequence[_Seen], *, initial: bool) -> None:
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
        fitted, cov, res = self._fit(np.array(x, dtype=np.float64), items)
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
        if self.config.model == "drift":
            lv_o, fv_o = self._origins()
            n = gauge_direction(fitted, lv_o, fv_o)
            self._gauge = n / float(np.linalg.norm(n))
        for s, r in zip(items, res, strict=True):
            self._nis.append(float(r * r))
            if r * r <= self._gate:
                s.accepted = True
                self.accepted += 1
                self._consecutive_rejections = 0
                self.history.append(self.estimate(s.obs.t))
            else:
                self._reject(s, f"residual {r:.1f} sigma at the window's fit")

    # --- the estimate -----------------------------------------------------------------------------

    def _status(self) -> tuple[EstimateStatus, float]:
        """The estimate's status and the factor its covariance is scaled by."""
        if self._check is None:
            return "prior", 1.0
        nis = np.array(self._nis)
        if nis.size >= _NIS_MIN:
            above = int(np.sum(nis > 1.0))
            if above > 0 and float(bdtrc(above - 1, nis.size, _P_NIS_ABOVE_1)) < _INCONSISTENT_P:
                return "inconsistent", max(1.0, float(np.median(nis)) / _CHI2_1_MEDIAN)
        return ("ambiguous" if self.ambiguous else "ok"), 1.0

    def _spread(self, t: float) -> FloatArray:
        """The second moment of the plausible placements' corrections about the best's, at ``t`` (2x2)."""
        check = self._check
        if check is None or not len(self.inputs.lv):
            return np.zeros((2, 2))
        found, p = check.found, self.config.init.ambiguity_probability
        kept = [(h, w) for h, w in zip(found.hypotheses, found.weights, strict=True) if w > p or h is found.best]
        lv = self.inputs.lv.at(t)
        q = np.array([lv.north, lv.east]) + self._correction_map(t) @ check.x
        best = found.best.correction(q)
        total = sum(w for _, w in kept)
        out = np.zeros((2, 2))
        for h, w in kept:
            d = h.correction(q) - best
            out += (w / total) * np.outer(d, d)
        return out

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t``, ``c = G x`` with covariance ``G P G^T``, and how far to trust it.

        The state is propagated forward from the last processed range (its
        process noise added) but never smoothed back: asked for an earlier
        time, the drift model maps its current state through ``G(t)`` and
        the offset model returns its current ``c``. Before the first placement
        this is the prior (``status="prior"``): ``c = 0`` and a covariance that
        grows with the distance. While the placement is ambiguous the spread of
        the plausible ones is added; when the innovations are inconsistent the
        covariance is scaled by the noise they show (module docstring).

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
        status, scale = self._status()
        cov = scale * (g @ p @ g.T)
        if status == "ambiguous":
            cov = cov + self._spread(t)
        cov = 0.5 * (cov + cov.T)
        return RelativeEstimate(
            float(t), float(c[0]), float(c[1]),
            (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1])), status,
        )  # fmt: skip

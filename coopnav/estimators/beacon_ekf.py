"""An EKF of one vehicle's pose from its DR and ranges to fixed beacons at known positions.

The state is the vehicle's ``(north, east, heading)``, optionally followed by a
range bias per beacon and a common range scale error. The prediction is the DR
increment in the body frame between the last state time and the next (a range
time or a DR sample), with the same distance-growing noise as the factor
graphs' odometry (:func:`~coopnav.estimators.graph.factors.odometry_noise`). Each
range updates it through the shared range model
(:func:`~coopnav.models.range.range_residual`), after a chi-square
gate on its normalised innovation like :mod:`coopnav.estimators.ekf`'s. The
filter is causal: a range waits until the DR covers its time, and is used at
that time; its estimate is recorded at every DR sample.

The settings are :class:`~coopnav.estimators.beacon_ekf_config.BeaconEkfConfig`
(re-exported here), the prediction and range models
:mod:`coopnav.estimators.beacon_ekf_model`.

**Lock-out recovery.** After ``gate.lockout`` gated rejections in a row (a DR
jump, a start far off: the covariance no longer admits the truth), the
position is placed again by a robust least-squares fix on exactly those
ranges, taken along the DR over their stretch
(:func:`~coopnav.estimators.beacon_fix.robust_fix`); the position's
covariance becomes the fix's. Each recovery is warned and counted in
``reinitialised``; a run with no usable fix keeps the filter as it is, and the
next rejections try again.
"""

from __future__ import annotations

import bisect
import logging
import math
from collections import deque

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from coopnav.errors import EstimatorError
from coopnav.estimators.beacon_ekf_config import BeaconEkfConfig
from coopnav.estimators.beacon_ekf_model import POSE_DIM, predict, range_model
from coopnav.estimators.beacon_fix import robust_fix
from coopnav.estimators.ekf import HxFunction
from coopnav.estimators.graph.factors import odometry_noise, pose_of
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray, wrap_angle
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate
from coopnav.models import horizontal_range
from coopnav.trajectory import Trajectory

_LOG = logging.getLogger(__name__)

__all__ = ["BeaconEkf", "BeaconEkfConfig"]


class BeaconEkf:
    """The fixed-beacon EKF (see the module docstring).

    Attributes:
        config: Its settings.
        track: The vehicle's DR track.
        accepted: Ranges used.
        rejected: Ranges the gate rejected.
        early_ranges: Ranges before the first DR sample (dropped).
        reinitialised: Lock-outs recovered by a robust fix on the rejected ranges.
        ignored: Messages not used, by kind.
    """

    def __init__(self, config: BeaconEkfConfig) -> None:
        """Wait for the first DR sample.

        Args:
            config: Settings.
        """
        self.config = config
        self._names = sorted(config.beacons)
        self._slot = {b: POSE_DIM + i for i, b in enumerate(self._names)} if config.ranges.bias else {}
        scaled = config.ranges.scale == "common"
        self._scale_slot = POSE_DIM + len(self._slot) if scaled else None
        self._dim = POSE_DIM + len(self._slot) + int(scaled)
        self._ekf = ExtendedKalmanFilter(dim_x=self._dim, dim_z=1)
        self._gate = config.gate.threshold
        self.smoothed = False
        self.vehicle = config.vehicle
        self.track: DrTrack | None = None
        self._at: DrPose | None = None  # the DR pose at the state's time
        self._pending: list[RangeMeasurement] = []
        self._history: list[tuple[float, float, float, float]] = []
        self._history_t: list[float] = []  # the history's times, for bisecting without a copy per query
        self.accepted = self.rejected = self.early_ranges = self.reinitialised = 0
        self.ignored: dict[str, int] = {}
        # The gated rejections in a row: beacon, horizontal range, sigma and the DR pose at each.
        self._locked: deque[tuple[str, float, float, DrPose]] = deque(maxlen=config.gate.lockout)

    @property
    def state(self) -> FloatArray:
        """A copy of the state."""
        return np.array(self._ekf.x, dtype=np.float64)

    @property
    def covariance(self) -> FloatArray:
        """A copy of the state covariance."""
        return np.array(self._ekf.P, dtype=np.float64)

    def _ignore(self, kind: str) -> None:
        self.ignored[kind] = self.ignored.get(kind, 0) + 1

    @property
    def ranges_used(self) -> int:
        """Ranges used in an update (those the gate let through)."""
        return self.accepted

    def add(self, msg: Message) -> bool:
        """Take one message (the vehicle's DR and its ranges to beacons; others are counted).

        Args:
            msg: Any record.

        Returns:
            Whether it is used (a range waiting for DR counts).
        """
        if isinstance(msg, NavSample):
            if self.vehicle is None:
                self.vehicle = msg.vehicle
            if msg.vehicle != self.vehicle:
                self._ignore("NavSample (other vehicle)")
                return False
            self._add_pose(DrPose.of(msg))
            return True
        if isinstance(msg, RangeMeasurement) and self._beacon_of(msg) is not None:
            if self.track is None or msg.t < self.track.origin.t:
                self.early_ranges += 1
                return False
            self._pending.append(msg)
            self._drain(self.track.last_t)
            return True
        self._ignore(type(msg).__name__)
        return False

    def finalize(self) -> None:
        """Nothing to do: a filter's estimate is final at each step."""

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction to add to the vehicle's DR position at ``t`` (default: its newest DR time).

        The filtered position recorded at the DR sample at or before ``t``, minus the
        DR there; the covariance is the current position covariance.

        Raises:
            EstimatorError: If no DR has arrived.
        """
        if not self._history or self.track is None:
            raise EstimatorError("no DR yet: the EKF starts at the vehicle's first DR sample")
        i = max(0, bisect.bisect_right(self._history_t, self._history_t[-1] if t is None else t) - 1)
        when, north, east, _ = self._history[i]
        dr = self.track.at(when)
        p = self._ekf.P
        cov = (float(p[0, 0]), float(p[0, 1]), float(p[1, 0]), float(p[1, 1]))
        return RelativeEstimate(float(when if t is None else t), north - dr.north, east - dr.east, cov)

    def _beacon_of(self, rng: RangeMeasurement) -> str | None:
        for end, other in ((rng.src, rng.dst), (rng.dst, rng.src)):
            if other in self.config.beacons and (self.vehicle is None or end == self.vehicle):
                return other
        return None

    def _add_pose(self, pose: DrPose) -> None:
        if self.track is None:
            self.track = DrTrack(self.vehicle or "vehicle")
            self.track.add(pose)
            self._start(pose)
        else:
            self.track.add(pose)
        self._drain(pose.t)
        self._predict_to(pose.t)
        x = self._ekf.x
        entry = (pose.t, float(x[0]), float(x[1]), float(x[2]))
        # One entry per DR time, in time order (a track's times increase strictly): a repeated
        # time takes the newest state; an older sample, sorted into the DR track, adds none
        # (the state has moved past it).
        if not self._history_t or pose.t > self._history_t[-1]:
            self._history.append(entry)
            self._history_t.append(pose.t)
        elif pose.t == self._history_t[-1]:
            self._history[-1] = entry

    def _start(self, pose: DrPose) -> None:
        cfg = self.config
        self._ekf.x = np.zeros(self._dim)
        self._ekf.x[:POSE_DIM] = (pose.north, pose.east, pose.heading)
        sigmas = [*cfg.prior.origin_sigmas()]
        sigmas += [cfg.ranges.bias_sigma_m] * len(self._slot)
        sigmas += [cfg.ranges.scale_sigma] * int(self._scale_slot is not None)
        self._ekf.P = np.diag(np.square(sigmas))
        self._at = pose

    def _drain(self, until: float) -> None:
        """Use every pending range the DR covers, in time order."""
        self._pending.sort(key=lambda r: r.t)
        while self._pending and self._pending[0].t <= until:
            self._update(self._pending.pop(0))

    def _predict_to(self, t: float) -> None:
        """Move the state along the DR increment from its time to ``t`` (nothing if not later)."""
        assert self.track is not None
        assert self._at is not None
        if t <= self._at.t:
            return
        dr = self.track.at(t)
        inc = pose_of(self._at).between(pose_of(dr))
        sigmas = np.asarray(odometry_noise(self.config.odometry, self.track, self._at.t, t).sigmas())
        self._ekf.x, self._ekf.P = predict(self._ekf.x, self._ekf.P, inc, sigmas)
        self._at = dr

    def measurement_model(self, beacon: str) -> tuple[HxFunction, HxFunction]:
        """The predicted horizontal range to a beacon ``h(x)`` (shape ``(1,)``) and its Jacobian ``(1, n)``.

        Args:
            beacon: The beacon.

        Returns:
            ``(hx, jacobian)``, exactly what filterpy's update is given.
        """
        where = np.asarray(self.config.beacons[beacon][:2], dtype=np.float64)
        return range_model(where, self._dim, self._slot.get(beacon), self._scale_slot)

    def _update(self, rng: RangeMeasurement) -> None:
        assert self.track is not None
        self._predict_to(rng.t)
        beacon = self._beacon_of(rng)
        assert beacon is not None
        dz = self.track.at(rng.t).depth - self.config.beacon_depth(beacon)
        z = float(horizontal_range(rng.range_m, dz).range_m)
        sigma = self.config.ranges.sigma(rng.sigma_m)
        hx, jacobian = self.measurement_model(beacon)
        h = jacobian(self._ekf.x)
        innovation = z - float(hx(self._ekf.x)[0])
        s = float((h @ self._ekf.P @ h.T)[0, 0]) + sigma**2
        if self.accepted + self.rejected >= self.config.gate.ungated_ranges and not innovation**2 / s <= self._gate:
            self.rejected += 1
            self._locked.append((beacon, z, sigma, self.track.at(rng.t)))
            if len(self._locked) >= self.config.gate.lockout:
                self._recover()
            return
        self._ekf.update(np.array([z]), jacobian, hx, R=sigma**2)
        self.accepted += 1
        self._locked.clear()

    def _recover(self) -> None:
        """Place the position again from the rejected run of ranges (module docstring)."""
        assert self._at is not None
        now = self._at
        turn = float(self._ekf.x[2]) - now.heading  # the filter's heading correction to the DR's
        c, s = math.cos(turn), math.sin(turn)
        run = list(self._locked)
        d = np.array([[pose.north - now.north, pose.east - now.east] for *_, pose in run])
        offsets = d @ np.array([[c, -s], [s, c]]).T
        beacons = np.array([self.config.beacons[b][:2] for b, *_ in run], dtype=np.float64)
        fix = robust_fix(beacons, offsets, np.array([r[1] for r in run]), np.array([r[2] for r in run]))
        if fix is None or 2 * fix.inliers < len(run):
            _LOG.warning("t=%.1f s: %d ranges rejected in a row and no robust fix from them; keeping the state",
                         now.t, len(run))  # fmt: skip
            return
        x, p = self._ekf.x.copy(), self._ekf.P.copy()
        jump = float(np.hypot(*(fix.position - x[:2])))
        x[:2] = fix.position
        p[:2, :] = 0.0
        p[:, :2] = 0.0
        p[:2, :2] = fix.covariance
        self._ekf.x, self._ekf.P = x, p
        self.reinitialised += 1
        self._locked.clear()
        _LOG.warning("t=%.1f s: %d ranges rejected in a row; position re-initialised %.1f m away by a robust fix "
                     "on them (%d inliers)", now.t, len(run), jump, fix.inliers)  # fmt: skip

    def trajectory(self) -> Trajectory:
        """The filtered pose at every DR sample so far.

        Raises:
            EstimatorError: If no DR has arrived.
        """
        if not self._history:
            raise EstimatorError("no DR yet: the EKF starts at the vehicle's first DR sample")
        h = np.array(self._history)
        return Trajectory(self.vehicle or "", h[:, 0], h[:, 1], h[:, 2], wrap_angle(h[:, 3]))

    def biases_m(self) -> dict[str, float]:
        """The estimated range bias per beacon (empty without ``ranges.bias``)."""
        return {b: float(self._ekf.x[i]) for b, i in self._slot.items()}

    def range_scale(self) -> float | None:
        """The estimated range scale error (``None`` without ``ranges.scale``)."""
        return None if self._scale_slot is None else float(self._ekf.x[self._scale_slot])

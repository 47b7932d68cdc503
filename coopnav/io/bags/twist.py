"""A DR track integrated from body-frame velocity messages (``TwistStamped``).

A velocity topic (a DVL's, or an INS's body velocity) has no position and no
heading, so coopnav integrates them, one integrator per topic:

* the track starts at north = east = depth = 0, heading 0, at the first
  message: a DR track's gauge, which the estimators' relative measurements
  fix like any DR origin;
* the twist is in the body frame, its axes by the same rule as a pose's
  (:func:`coopnav.io.bags.odometry.detect_frame`): a ``header.frame_id`` ending
  in ``_ned`` (or a vehicle's ``frame = "ned"``) is forward-right-down, with
  ``angular.z`` the heading rate; anything else is REP-103's forward-left-up,
  where starboard is ``-linear.y``, down is ``-linear.z`` and the heading rate
  is ``-angular.z``;
* between two messages the velocities and the yaw rate are taken to change
  linearly (a first-order hold), so each step is the trapezoid rule: the
  heading gains ``dt (r0 + r1) / 2``, then north, east and depth gain ``dt``
  times the mean of their rates at the two ends, each end's body velocity
  turned by its own heading. That is exact for a straight run at any speed
  profile and second-order accurate in a turn;
* a gap longer than :data:`GAP_WARN_S` is integrated by the same rule and
  logged as a warning (the track there is a guess);
* a message stamped before the previous one is rejected (``invalid``): a track
  cannot be integrated backwards. One stamped at the same time repeats the held
  state, so an exact copy is screened as a duplicate like any other record;
* a message the screen rejects (a stamp no bag holds, :func:`~coopnav.io.screen.stamp_rejection`)
  is rejected before it moves the track, so one garbage stamp does not strand
  every later message "before the previous one".
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

from coopnav.frames import wrap_scalar
from coopnav.io.bags.odometry import Frame
from coopnav.io.screen import Rejection, time_rejection
from coopnav.messages import NavSample

logger = logging.getLogger(__name__)
#: Velocity topics run at 1-10 Hz (DVL pings, INS output), so a 5 s gap is at least five missed samples.
GAP_WARN_S = 5.0


@dataclass(frozen=True, slots=True)
class BodyRates:
    """One message's rates in coopnav's NED/FRD convention.

    Attributes:
        surge: Forward speed (m/s).
        sway: Starboard speed (m/s).
        heave: Downward speed (m/s).
        yaw_rate: Heading rate (rad/s, clockwise seen from above).
    """

    surge: float
    sway: float
    heave: float
    yaw_rate: float

    def finite(self) -> bool:
        """Whether every rate is a finite number."""
        return all(math.isfinite(v) for v in (self.surge, self.sway, self.heave, self.yaw_rate))


def body_rates(twist: Any, frame: Frame) -> BodyRates:
    """A ``geometry_msgs/Twist`` as FRD rates.

    Args:
        twist: The twist (``linear`` and ``angular`` vectors).
        frame: ``"ned"`` for forward-right-down axes, ``"enu"`` for forward-left-up.

    Returns:
        The rates.
    """
    lin, ang = twist.linear, twist.angular
    sign = 1.0 if frame == "ned" else -1.0  # FLU's y and z point the other way
    return BodyRates(float(lin.x), sign * float(lin.y), sign * float(lin.z), sign * float(ang.z))


@dataclass(slots=True)
class _State:
    t: float
    north: float
    east: float
    depth: float
    heading: float  # unwrapped, so the trapezoid never sees a jump of 2 pi
    rates: BodyRates

    def velocity(self) -> tuple[float, float]:
        """North and east speed (m/s)."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        return self.rates.surge * c - self.rates.sway * s, self.rates.surge * s + self.rates.sway * c


class TwistIntegrator:
    """Integrates one topic's body rates into DR samples (see the module docstring)."""

    def __init__(self, topic: str, vehicle: str) -> None:
        """Start with no message.

        Args:
            topic: The topic, for messages.
            vehicle: The vehicle the samples belong to.
        """
        self.topic = topic
        self.vehicle = vehicle
        self._state: _State | None = None

    def add(self, t: float, rates: BodyRates) -> NavSample | Rejection:
        """The DR sample at one more message.

        Args:
            t: The message's time (s).
            rates: Its rates.

        Returns:
            The sample, or why the message cannot extend the track (the track is
            then unchanged).
        """
        if not (math.isfinite(t) and rates.finite()):
            return Rejection("invalid", f"a twist at t={t!r} has a non-finite value ({rates}); it cannot be integrated")
        # The screen's stamp check, first: a garbage stamp must not move the track (nor look "backwards").
        bad_stamp = time_rejection(t, "NavSample", "t")
        if bad_stamp is not None:
            return bad_stamp
        prev = self._state
        if prev is None:
            return self._commit(_State(t, 0.0, 0.0, 0.0, 0.0, rates))
        dt = t - prev.t
        if dt < 0.0:
            detail = f"a twist at t={t!r} s is stamped before the previous one ({prev.t!r} s); it is not integrated"
            return Rejection("invalid", detail)
        if dt == 0.0:
            return self._sample(_State(t, prev.north, prev.east, prev.depth, prev.heading, rates))
        if dt > GAP_WARN_S:
            logger.warning(
                "%s: %.3f s without a twist before t=%.3f s; the DR track across the gap assumes the velocity "
                "changed linearly",
                self.topic,
                dt,
                t,
            )
        heading = prev.heading + dt * (prev.rates.yaw_rate + rates.yaw_rate) / 2.0
        nxt = _State(t, prev.north, prev.east, prev.depth + dt * (prev.rates.heave + rates.heave) / 2.0, heading, rates)
        (vn0, ve0), (vn1, ve1) = prev.velocity(), nxt.velocity()
        nxt.north += dt * (vn0 + vn1) / 2.0
        nxt.east += dt * (ve0 + ve1) / 2.0
        return self._commit(nxt)

    def _commit(self, state: _State) -> NavSample:
        self._state = state
        return self._sample(state)

    def _sample(self, s: _State) -> NavSample:
        speed = math.hypot(s.rates.surge, s.rates.sway)
        return NavSample(s.t, self.vehicle, s.north, s.east, s.depth, wrap_scalar(s.heading), speed)

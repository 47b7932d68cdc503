"""Frame and angle conventions: the only module that knows how to rotate.

coopnav works in a local North-East-Down (NED) frame. Horizontal vectors are
arrays whose last axis is ``(north, east)`` in metres. Angles (headings,
courses, compass biases) are radians measured from north toward east, so a
vector's course is ``atan2(east, north)``. Degrees appear only at the CLI and
configuration edge (:func:`deg_to_rad`).

A rotation by ``theta`` turns a vector clockwise on a north-up chart: north
rotated by +90 degrees points east. This is the rotation the thesis applies to
preprogrammed test points (Eq. 12) and the one a compass bias applies to a
dead-reckoned track.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from coopnav.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
_TWO_PI = 2.0 * math.pi
ArrayLike = npt.ArrayLike


def deg_to_rad(value_deg: float, *, name: str, low: float = -360.0, high: float = 360.0) -> float:
    """Convert a user-given angle in degrees to radians, checking its range.

    Args:
        value_deg: The angle in degrees.
        name: The option or field name, used in the error message.
        low: Smallest accepted value (inclusive).
        high: Largest accepted value (inclusive).

    Returns:
        The angle in radians.

    Raises:
        ConfigError: If the value is not finite or lies outside ``[low, high]``.
    """
    if not math.isfinite(value_deg) or not low <= value_deg <= high:
        raise ConfigError(f"{name}={value_deg!r} deg is outside [{low:g}, {high:g}]; give an angle in that range")
    return math.radians(value_deg)


def wrap_angle(theta: ArrayLike) -> FloatArray:
    """Wrap angles to ``[-pi, pi)``.

    Args:
        theta: Angles in radians, any shape.

    Returns:
        The wrapped angles, same shape.
    """
    t = np.asarray(theta, dtype=np.float64)
    wrapped = (t + math.pi) % (2.0 * math.pi) - math.pi
    # Rounding in the modulo can land a value just below -pi on +pi itself.
    return np.asarray(np.where(wrapped >= math.pi, wrapped - 2.0 * math.pi, wrapped), dtype=np.float64)


def wrap_scalar(theta: float) -> float:
    """Wrap one angle to ``[-pi, pi)``: :func:`wrap_angle` for a Python float.

    The same arithmetic without numpy, for per-step code where an array call's
    microseconds of overhead matter; the two give identical results.

    Args:
        theta: Angle in radians.

    Returns:
        The wrapped angle in radians.
    """
    wrapped = (theta + math.pi) % _TWO_PI - math.pi
    return wrapped - _TWO_PI if wrapped >= math.pi else wrapped


def unit_vector(theta: ArrayLike) -> FloatArray:
    """The unit horizontal vector pointing along heading ``theta``.

    Args:
        theta: Headings in radians, shape ``S``.

    Returns:
        ``(north, east)`` components, shape ``S + (2,)``.
    """
    if isinstance(theta, (float, int)):
        # The planner calls this per control step with one heading: np.stack's array
        # machinery costs about 20x the two libm calls, a fifth of a simulated mission.
        return np.array((math.cos(theta), math.sin(theta)))
    t = np.asarray(theta, dtype=np.float64)
    return np.stack([np.cos(t), np.sin(t)], axis=-1)


def rotate(vectors: ArrayLike, theta: ArrayLike) -> FloatArray:
    """Rotate horizontal vectors by heading angle ``theta`` (clockwise on a chart).

    Args:
        vectors: ``(north, east)`` vectors, shape ``S + (2,)``.
        theta: Rotation angles in radians, broadcastable against ``S``.

    Returns:
        The rotated vectors, shape ``broadcast(S, shape(theta)) + (2,)``.
    """
    v = np.asarray(vectors, dtype=np.float64)
    t = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(t), np.sin(t)
    north = v[..., 0] * c - v[..., 1] * s
    east = v[..., 0] * s + v[..., 1] * c
    return np.stack([north, east], axis=-1)


def course_of(vectors: ArrayLike) -> FloatArray:
    """The course (heading of travel) of horizontal vectors, ``atan2(east, north)``.

    Args:
        vectors: ``(north, east)`` vectors, shape ``S + (2,)``.

    Returns:
        Courses in radians in ``(-pi, pi]``, shape ``S``.
    """
    v = np.asarray(vectors, dtype=np.float64)
    return np.asarray(np.arctan2(v[..., 1], v[..., 0]), dtype=np.float64)


def left_normal(vectors: ArrayLike) -> FloatArray:
    """Rotate vectors by -90 degrees: the normal on the port side of the direction.

    Args:
        vectors: ``(north, east)`` vectors, shape ``S + (2,)``.

    Returns:
        The port-side normals, same shape and length.
    """
    v = np.asarray(vectors, dtype=np.float64)
    return np.stack([v[..., 1], -v[..., 0]], axis=-1)


def carried(anchor: ArrayLike, anchor_dr: ArrayLike, dr: ArrayLike) -> FloatArray:
    """Poses carried from anchors by dead reckoning: ``anchor (+) (anchor_dr (-) dr)``.

    The DR step from each anchor's DR pose to the wanted DR pose, turned into the anchor's
    body frame and out again by the anchor's (smoothed) heading: how a smoother's keyframe
    estimate extends to the DR samples between keyframes.

    Args:
        anchor: ``(north, east, heading)`` anchor poses, shape ``(N, 3)``.
        anchor_dr: The DR poses at the anchors' times, shape ``(N, 3)``.
        dr: The DR poses to carry to, shape ``(N, 3)``.

    Returns:
        ``(north, east, heading)``, shape ``(N, 3)``, the heading wrapped as :func:`wrap_angle` wraps.
    """
    a, a_dr, d = (np.asarray(x, dtype=np.float64) for x in (anchor, anchor_dr, dr))
    turn = a[:, 2] - a_dr[:, 2]
    position = a[:, :2] + rotate(d[:, :2] - a_dr[:, :2], turn)
    return np.column_stack([position, wrap_angle(turn + d[:, 2])])

"""The FV's lost-communications loiter (thesis Appendix C).

When the acoustic link drops, the thesis's FV stops following and circles a
small box around where it was, at a fixed default speed, until the LV is heard
again. The box here is four corners ``half_width_m`` from the centre along
each axis, visited clockwise on a north-up chart starting at the north-east
corner. (Appendix C's Java listing commands its four points 10 m along each
axis from the centre, a diamond of the same half-width; the corner box keeps
the same extent and makes the legs straight north/south and east/west.)
"""

from __future__ import annotations

from collections.abc import Sequence

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.messages import Point2

#: Appendix C's loiter half-width (m).
LOITER_HALF_WIDTH_M = 10.0
#: Appendix C's ``DEFAULT_SPEED`` for ARIES while loitering (m/s; 1.543 m/s is 3 knots).
LOITER_SPEED_MPS = 1.543

# (north sign, east sign) of each corner, clockwise from north-east.
_CORNER_SIGNS = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))

LoiterBox = tuple[Point2, Point2, Point2, Point2]


def loiter_box(center: Point2, half_width_m: float = LOITER_HALF_WIDTH_M) -> LoiterBox:
    """The four loiter corners around ``center``.

    Args:
        center: The loiter centre ``(north, east)`` (m), normally the FV's
            position when communications were lost.
        half_width_m: Distance of each side from the centre (m, > 0).

    Returns:
        The corners north-east, south-east, south-west, north-west: clockwise
        on a north-up chart.

    Raises:
        ConfigError: If ``half_width_m`` is not positive and finite.
    """
    h = validate.positive("half_width_m", half_width_m, "m")
    ne, se, sw, nw = ((float(center[0] + n * h), float(center[1] + e * h)) for n, e in _CORNER_SIGNS)
    return (ne, se, sw, nw)


def next_loiter_point(
    box: Sequence[Point2],
    fv_position: Point2,
    arrival_radius_m: float,
    current_index: int,
) -> int:
    """The index of the loiter point to steer for.

    The FV keeps its current point until it is within ``arrival_radius_m`` of
    it, then moves on to the next one, wrapping after the last.

    Args:
        box: The loiter points in visiting order (from :func:`loiter_box`).
        fv_position: The FV's position (m).
        arrival_radius_m: Distance at which a point counts as reached (m, > 0).
        current_index: The point currently steered for.

    Returns:
        ``current_index`` or the next index (mod ``len(box)``).

    Raises:
        ConfigError: If the box is empty, the radius is not positive or the
            index is outside the box.
    """
    if not box:
        raise ConfigError("box is empty; give the loiter points, e.g. from loiter_box()")
    radius = validate.positive("arrival_radius_m", arrival_radius_m, "m")
    validate.int_at_least("current_index", current_index, 0)
    if current_index >= len(box):
        raise ConfigError(f"current_index={current_index!r} is outside the box's {len(box)} points")
    target = box[current_index]
    dn, de = target[0] - fv_position[0], target[1] - fv_position[1]
    if dn * dn + de * de <= radius * radius:
        return (current_index + 1) % len(box)
    return current_index

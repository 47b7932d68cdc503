"""The pure follow-the-leader (FTL) carrot planner of the thesis's Chapter VI.

The follower (FV) steers for a *carrot*: the leader's (LV's) current waypoint
moved ``d_offset`` astern along the LV's course (Eqs. 26, 29, 30), where
``d_offset`` grows with the DR error both vehicles have accumulated since the
last relative-navigation correction (Eq. 27). The FV's speed is chosen so it
reaches the carrot when the LV reaches its waypoint (Eqs. 31-32), clamped to
the FV's limits; :mod:`coopnav.planner.safety` caps it and keeps every
commanded point clear of the LV. Settings: :mod:`coopnav.planner.ftl_config`.

Everything here is a pure function of its arguments: no state, no I/O. Points
are ``(north, east)`` metres, angles radians from north toward east (see
:mod:`coopnav.frames`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coopnav import validate
from coopnav.errors import MessageError
from coopnav.frames import unit_vector, wrap_scalar
from coopnav.messages import Point2, RelativeEstimate, StatusReport
from coopnav.models.motion import dead_reckon
from coopnav.planner.formation import formation_waypoint
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.lv_belief import corrected_point
from coopnav.planner.safety import clamp_speed, gap_limited_speed, safe_waypoint

_PERCENT = 100.0
# Eq. 26: the carrot lies astern of the LV's waypoint, opposite the LV's course.
_ASTERN_RAD = math.pi
_QUARTER_TURN_RAD = math.pi / 2.0


@dataclass(frozen=True, slots=True)
class FtlCommand:
    """What the FTL planner tells the FV to do.

    Attributes:
        waypoint: The commanded FV waypoint (the carrot after the safety rule).
        speed: The commanded FV speed (m/s, within the FV's limits).
        d_offset_m: The carrot's distance astern of the LV's waypoint (Eq. 27).
        carrot: The carrot before the safety rule (Eqs. 29-30).
        lv_estimate: The corrected LV position extrapolated to the plan time.
        safety_adjusted: Whether the safety rule moved the carrot.
    """

    waypoint: Point2
    speed: float
    d_offset_m: float
    carrot: Point2
    lv_estimate: Point2
    safety_adjusted: bool


def offset_distance(
    cfg: FtlConfig, lv_distance_since_correction_m: float, fv_distance_since_correction_m: float
) -> float:
    """The carrot's distance astern of the LV's waypoint (Eq. 27).

    ``d_offset = LV distance x LV rate + FV distance x FV rate + d_min``: the
    worst-case DR error each vehicle has gathered since the last correction,
    so that even if both errors point toward each other the vehicles stay
    ``d_min`` apart. (:func:`plan` adds :func:`uncertainty_allowance` of the
    correction's own covariance when an estimator gives one.)

    Args:
        cfg: Planner settings (error rates in %DT, ``d_min_m``).
        lv_distance_since_correction_m: Distance the LV has travelled since the
            last relative-navigation correction (m, >= 0).
        fv_distance_since_correction_m: The same for the FV (m, >= 0).

    Returns:
        ``d_offset`` in metres (>= ``cfg.d_min_m``).

    Raises:
        ConfigError: If a distance is negative or not finite.
    """
    lv_m = validate.non_negative("lv_distance_since_correction_m", lv_distance_since_correction_m, "m")
    fv_m = validate.non_negative("fv_distance_since_correction_m", fv_distance_since_correction_m, "m")
    lv_error_m = lv_m * cfg.lv_error_rate_percent_dt / _PERCENT
    fv_error_m = fv_m * cfg.fv_error_rate_percent_dt / _PERCENT
    return lv_error_m + fv_error_m + cfg.d_min_m


def largest_sigma(covariance: tuple[float, float, float, float]) -> float:
    """The one-sigma along the most uncertain direction of a 2x2 covariance (m).

    Args:
        covariance: Row-major ``(nn, ne, en, ee)``.

    Returns:
        The square root of its largest eigenvalue (0 for a zero matrix).
    """
    nn, ne, en, ee = covariance
    mean, half_diff, off = (nn + ee) / 2.0, (nn - ee) / 2.0, (ne + en) / 2.0
    return math.sqrt(max(mean + math.hypot(half_diff, off), 0.0))


def sigma_along(covariance: tuple[float, float, float, float], direction: Point2) -> float:
    """The one-sigma of a 2x2 covariance along a unit direction (m).

    Args:
        covariance: Row-major ``(nn, ne, en, ee)``.
        direction: A unit vector ``(north, east)``.

    Returns:
        ``sqrt(u^T C u)`` (0 for a zero matrix).
    """
    nn, ne, en, ee = covariance
    un, ue = direction
    return math.sqrt(max(nn * un * un + (ne + en) * un * ue + ee * ue * ue, 0.0))


def uncertainty_allowance(
    cfg: FtlConfig, covariance: tuple[float, float, float, float], line: Point2, observed_error_m: float = 0.0
) -> float:
    """What a running estimate's uncertainty adds to the carrot's offset (m; see ``FtlConfig.offset_rule``).

    The covariance's allowance, but never less than the error a range has
    shown: a range measures the distance between the vehicles, so the latest
    range's disagreement with the corrected LV position is error the estimate
    has whatever its covariance claims (a range-only estimate can settle on a
    wrong solution, a straight run's mirror image, with a small covariance).

    Args:
        cfg: Planner settings.
        covariance: The correction's covariance, row-major.
        line: Unit vector from the LV estimate toward the FV (for ``"along"``).
        observed_error_m: How far the latest range disagreed with the corrected LV position (m, >= 0).

    Returns:
        The allowance (m, >= 0).
    """
    if cfg.offset_rule == "along":
        allowance = cfg.separation_z * sigma_along(covariance, line)
    else:
        allowance = cfg.offset_sigmas * largest_sigma(covariance)
    return max(allowance, validate.non_negative("observed_error_m", observed_error_m, "m"))


def carrot_waypoint(lv_wp: Point2, lv_course: float, d_offset: float, starboard_m: float = 0.0) -> Point2:
    """The FV's waypoint: the LV's waypoint moved ``d_offset`` astern (Eqs. 26, 29, 30), and abeam in a formation.

    Args:
        lv_wp: The LV's current waypoint ``(north, east)`` (m).
        lv_course: The LV's course to that waypoint (rad).
        d_offset: Distance astern (m, >= 0), normally from :func:`offset_distance`.
        starboard_m: Distance to the right of the LV's course (m; negative: to port;
            ``FtlConfig.starboard_m``).

    Returns:
        The carrot ``(north, east)`` (m).

    Raises:
        ConfigError: If ``d_offset`` is negative or an offset is not finite.
    """
    d = validate.non_negative("d_offset", d_offset, "m")
    s = validate.finite("starboard_m", starboard_m, "m")
    theta_offset = wrap_scalar(lv_course + _ASTERN_RAD)  # Eq. 26
    direction = unit_vector(theta_offset)
    # Starboard of a course from north toward east is the course turned a quarter turn clockwise.
    right = unit_vector(lv_course + _QUARTER_TURN_RAD)
    # Eqs. 29, 30 (and the formation's offset abeam).
    return (float(lv_wp[0] + d * direction[0] + s * right[0]), float(lv_wp[1] + d * direction[1] + s * right[1]))


def fv_speed(
    cfg: FtlConfig,
    fv_position: Point2,
    carrot: Point2,
    lv_position: Point2,
    lv_wp: Point2,
    lv_speed: float,
    *,
    lv_course: float | None = None,
) -> float:
    """The FV speed that brings it to the carrot as the LV reaches its waypoint (Eqs. 31-32).

    ``speed = |carrot - fv| / (|lv_wp - lv| / lv_speed)``, clamped to
    ``[fv_min_speed_mps, fv_max_speed_mps]``. The cases where Eq. 31's time is
    zero or undefined are decided, in this order, without dividing by zero:

    * FV already at the carrot: minimum speed (nowhere to go).
    * LV at (or, when ``lv_course`` is given, past) its waypoint: maximum
      speed (the LV has arrived, so the FV is late).
    * LV stopped short of its waypoint: minimum speed (it will take forever).

    Args:
        cfg: Planner settings (the speed limits).
        fv_position: The FV's position (m).
        carrot: The FV's waypoint (m).
        lv_position: The (corrected) LV position (m).
        lv_wp: The (corrected) LV waypoint (m).
        lv_speed: The LV's planned speed (m/s, >= 0).
        lv_course: The LV's course (rad). When given, an LV whose waypoint is
            behind it (negative along-course distance) counts as arrived;
            without it only the distance is known.

    Returns:
        The commanded FV speed (m/s).

    Raises:
        ConfigError: If ``lv_speed`` is negative or not finite.
    """
    v_lv = validate.non_negative("lv_speed", lv_speed, "m/s")
    fv_to_carrot_m = math.hypot(carrot[0] - fv_position[0], carrot[1] - fv_position[1])
    to_wp = (lv_wp[0] - lv_position[0], lv_wp[1] - lv_position[1])
    lv_to_wp_m = math.hypot(*to_wp)
    if lv_course is not None:
        ahead = unit_vector(lv_course)
        if to_wp[0] * ahead[0] + to_wp[1] * ahead[1] < 0.0:
            lv_to_wp_m = 0.0  # past its waypoint: it has arrived as far as timing goes
    if fv_to_carrot_m == 0.0:
        return cfg.fv_min_speed_mps
    if lv_to_wp_m == 0.0:
        return cfg.fv_max_speed_mps
    if v_lv == 0.0:
        return cfg.fv_min_speed_mps
    # distance * speed / distance rather than distance / time: never inf/inf.
    required = fv_to_carrot_m * v_lv / lv_to_wp_m
    return min(cfg.fv_max_speed_mps, max(cfg.fv_min_speed_mps, required))


def _line(lv: Point2, fv: Point2, lv_course: float) -> Point2:
    """Unit vector from the LV estimate to the FV; astern of the LV's course where they coincide."""
    dn, de = fv[0] - lv[0], fv[1] - lv[1]
    norm = math.hypot(dn, de)
    if norm == 0.0:
        astern = unit_vector(wrap_scalar(lv_course + _ASTERN_RAD))
        return (float(astern[0]), float(astern[1]))
    return (dn / norm, de / norm)


def plan(
    cfg: FtlConfig,
    report: StatusReport,
    correction: RelativeEstimate | None,
    fv_position: Point2,
    lv_distance_since_correction_m: float,
    fv_distance_since_correction_m: float,
    t: float,
    *,
    observed_error_m: float = 0.0,
) -> FtlCommand:
    """One FTL planning step from the LV's latest status report.

    The report's position and waypoint are both in the LV's DR frame, so the
    correction (Eq. 24) is added to each. The corrected position is
    extrapolated from ``report.t_sent`` to ``t`` along the reported course and
    speed. The carrot is ``d_offset`` (Eq. 27) astern of the corrected
    waypoint (in a formation: of :func:`formation_waypoint`, the waypoint on the
    LV's track moved ``cfg.starboard_m`` abeam), the speed comes from Eqs. 31-32, and the safety rule is applied
    last against the extrapolated LV estimate.

    A report without a current waypoint puts the carrot directly astern of the
    extrapolated LV. That carrot moves with the LV and has no arrival time, so
    the FV is commanded the LV's own speed (clamped): station keeping.

    Args:
        cfg: Planner settings.
        report: The LV's latest status report.
        correction: The relative-navigation correction to add to the LV's
            reported positions, or ``None`` for no correction yet.
        fv_position: The FV's own (DR) position (m).
        lv_distance_since_correction_m: LV distance travelled since the last correction (m).
        fv_distance_since_correction_m: FV distance travelled since the last correction (m).
        t: The plan time (s, on the report's time base, >= ``report.t_sent``).
        observed_error_m: How far the latest range disagreed with the corrected LV
            position (m): the least allowance a correction gets (:func:`uncertainty_allowance`).

    Returns:
        The command.

    Raises:
        MessageError: If ``t`` is not finite or precedes the report's send time.
        ConfigError: If a distance is negative or not finite.
    """
    if not math.isfinite(t) or t < report.t_sent:
        raise MessageError(
            f"plan time t={t!r} precedes StatusReport.t_sent={report.t_sent!r}; plan with a report already sent"
        )
    lv_north, lv_east = corrected_point((report.north, report.east), correction)
    lv_est = dead_reckon(lv_north, lv_east, report.course, report.speed, t - report.t_sent)
    d_offset = offset_distance(cfg, lv_distance_since_correction_m, fv_distance_since_correction_m)
    if correction is not None:
        line = _line(lv_est, fv_position, report.course)
        d_offset += uncertainty_allowance(cfg, correction.covariance, line, observed_error_m)
    lv_wp: Point2 | None = None
    if report.current_wp is None:
        carrot = carrot_waypoint(lv_est, report.course, d_offset, cfg.starboard_m)
        speed = clamp_speed(cfg, report.speed)
    else:
        lv_wp = corrected_point(report.current_wp, correction)
        nxt = None if report.next_wp is None else corrected_point(report.next_wp, correction)
        # Astern of the LV's waypoint on the FV's own track: in a formation, the moved track.
        carrot = carrot_waypoint(formation_waypoint(lv_wp, report.course, nxt, cfg.starboard_m), report.course,
                                 d_offset)  # fmt: skip
        speed = fv_speed(cfg, fv_position, carrot, lv_est, lv_wp, report.speed, lv_course=report.course)
    speed = gap_limited_speed(cfg, speed, fv_position, lv_est, report.speed, cfg.slot_distance(d_offset))
    waypoint, adjusted = safe_waypoint(cfg, carrot, fv_position, lv_est, lv_course=report.course, lv_wp=lv_wp)
    return FtlCommand(
        waypoint=waypoint,
        speed=speed,
        d_offset_m=d_offset,
        carrot=carrot,
        lv_estimate=lv_est,
        safety_adjusted=adjusted,
    )

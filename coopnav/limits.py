"""The largest values coopnav accepts anywhere, each with the reason it is that large.

Every bound is checked where a config value enters (a dataclass's
``__post_init__``, through :mod:`coopnav.validate`), so a CLI flag, a TOML key
and an API call get the same one-line message, naming the limit and why. The
bounds are far above any real mission; they exist so that a typo such as
``1e308`` fails at once instead of overflowing later arithmetic into NaN or
running for years.
"""

from __future__ import annotations

from dataclasses import dataclass

_SECONDS_PER_DAY = 86_400.0
_MISSION_DAYS = 30.0


@dataclass(frozen=True, slots=True)
class Limit:
    """A largest allowed value and why.

    Attributes:
        value: The largest allowed value.
        why: The reason, short enough for a one-line message.
    """

    value: float
    why: str


#: Simulated time, DR time, transit time, delay: 30 days is longer than any AUV
#: mission on one charge (long-range gliders aside, days to a few weeks).
DURATION_S = Limit(_MISSION_DAYS * _SECONDS_PER_DAY, "30 days, longer than any AUV mission")

#: Simulation steps: 30 days at the default 0.1 s step. Two vehicles run about
#: 4e4 steps a second, so this is about 10 minutes of wall time, never days.
_DEFAULT_DT_S = 0.1
SIM_STEPS = Limit(DURATION_S.value / _DEFAULT_DT_S, "30 days at the default 0.1 s step")

#: Speed: 25 m/s (about 50 knots) is a heavyweight torpedo's top speed; no
#: survey AUV comes near it (1-3 m/s).
SPEED_MPS = Limit(25.0, "about 50 knots, faster than any underwater vehicle")

#: Depth: the Challenger Deep, the ocean's deepest point, is 10 935 m.
DEPTH_M = Limit(11_000.0, "deeper than the Challenger Deep")

#: A speed sensor's scale error (a fraction): one reading double the speed is
#: broken, not biased (survey DVLs and prop-rpm models are within a few percent).
SPEED_SCALE_ERROR = Limit(1.0, "a sensor reading double the speed is broken, not biased")

#: Lengths, coordinates, ranges: Earth's circumference (40 075 km) bounds any
#: distance in a local NED frame, and keeps squares and sums far from overflow.
DISTANCE_M = Limit(40_075_000.0, "Earth's circumference")

#: Waypoints of one mission: building 100 000 takes about 1 s and tens of MB.
#: A 30-day raster of 200 m lines at 1.5 m/s has about 18 000 lines (36 000
#: waypoints), so no mission the simulator can fly needs more.
MISSION_WAYPOINTS = Limit(100_000, "more than a 30-day raster needs; each is kept in memory")

#: Raster lines: two waypoints per line.
RASTER_LINES = Limit(MISSION_WAYPOINTS.value // 2, "two waypoints per line, at most 100 000 waypoints")

#: Ranges one study setting simulates (runs x corrections x TPs): each keeps
#: about 300 bytes of tracks and costs 3-9 us, so 2e6 is about 0.6 GB and
#: seconds; the thesis's largest experiment (Fig. 52) takes 98 000.
STUDY_RANGES = Limit(2_000_000, "about 0.6 GB of tracks, 20x the thesis's largest experiment")

#: Values of one sweep: a figure's x axis; the thesis's longest sweep has 16,
#: and each value is one setting (at most STUDY_RANGES), run with a progress bar.
SWEEP_VALUES = Limit(100, "a figure's x axis, 6x the thesis's longest sweep")

#: Successive corrections: a round costs about 3 ms whatever the run count,
#: so 1000 rounds are seconds per swept value; the thesis repeats a handful.
STUDY_CORRECTIONS = Limit(1_000, "about 3 ms a round, seconds per setting")

#: DR noise per metre travelled (a fraction): noise as large as the distance
#: itself says nothing about where the vehicle went (DR is 0.1-5 % of distance).
DISTANCE_FRACTION = Limit(1.0, "an error as large as the distance travelled")

#: The same bound in percent of the distance travelled (an offset's growth rate).
DISTANCE_PERCENT = Limit(100.0, "an error growing as fast as the vehicles travel")

#: A heading-bias random walk: 180 deg/sqrt(h) loses the heading within the hour
#: (a magnetic compass drifts well under 10 deg/sqrt(h)).
HEADING_WALK_DEG_PER_SQRT_H = Limit(180.0, "a heading lost within the hour")

#: A random walk of a sine or a scale fraction per sqrt(s): 1 crosses the whole
#: range of a sine in one second.
UNIT_WALK_PER_SQRT_S = Limit(1.0, "its whole range in one second")

#: A robust kernel's width in range sigmas: at 100 sigmas no range is ever
#: down-weighted; use kind "none" for that (the default Cauchy width is 2.4).
KERNEL_WIDTH_SIGMAS = Limit(100.0, "a kernel that wide down-weights nothing; use kind 'none'")

#: An output's sample rate (``coopnav smooth --bag-rate``): no navigation sensor logs faster,
#: and a faster rate keeps every DR sample anyway.
OUTPUT_RATE_HZ = Limit(1000.0, "faster than any navigation sensor logs")

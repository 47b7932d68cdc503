"""What every relative estimator of a pair takes in: two DR tracks and the ranges between them.

The stream holds the FV's own DR (:class:`~coopnav.messages.NavSample`), the
LV's position either as status reports (onboard) or as its full DR (when
smoothing a recovered log), and the ranges between the two.
:class:`RelativeInputs` sorts those into two DR tracks and a range list,
counting (never silently dropping) what it cannot use.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from typing import NamedTuple

from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.models import horizontal_range
from coopnav.models.drift import DriftPrior

_LOG = logging.getLogger(__name__)


class RangeObs(NamedTuple):
    """A range ready for an estimator: both DR poses at its time and the horizontal range.

    Attributes:
        t: Time the range applies to.
        fv: The FV's DR pose then.
        lv: The LV's DR pose then (interpolated, or extrapolated from its last report).
        range_m: The measured slant range.
        horizontal_m: The range projected with the known depth difference.
        sigma_m: Its one-sigma noise.
        dz_m: FV depth minus LV depth.
    """

    t: float
    fv: DrPose
    lv: DrPose
    range_m: float
    horizontal_m: float
    sigma_m: float
    dz_m: float

    @property
    def d(self) -> tuple[float, float]:
        """FV minus LV DR position (the thesis's Eq. 14)."""
        return (self.fv.north - self.lv.north, self.fv.east - self.lv.east)


class RelativeInputs:
    """The FV's and the LV's DR tracks and the ranges between them, from a message stream.

    Attributes:
        pair: The two vehicles.
        fv: The FV's DR track.
        lv: The LV's DR track (full DR if any ``NavSample`` of the LV arrives,
            else its status reports).
        ranges: Ranges between the pair, in arrival order.
        pending: Ranges waiting for the FV's DR to reach their time.
        processed: Ranges handed to the estimator, in the order it took them.
        ignored: Counts of messages not about the pair, by kind.
    """

    def __init__(self, pair: Pair) -> None:
        """Start with nothing.

        Args:
            pair: The two vehicles.
        """
        self.pair = pair
        self.fv = DrTrack(pair.fv)
        self.lv = DrTrack(pair.lv)
        self.lv_source: str | None = None
        self.ranges: list[RangeMeasurement] = []
        self.pending: list[RangeMeasurement] = []
        self.processed: list[RangeMeasurement] = []
        self.ignored: Counter[str] = Counter()

    def add(self, msg: Message) -> bool:
        """File one message.

        Args:
            msg: Any record.

        Returns:
            Whether it is used: the pair's DR, the LV's status reports while its
            full DR is not logged, and ranges between the pair. Anything else is
            counted in ``ignored`` by kind.
        """
        pair = self.pair
        if isinstance(msg, NavSample) and msg.vehicle in (pair.fv, pair.lv):
            if msg.vehicle == pair.lv and self.lv_source != "nav":
                self._lv_from("nav")  # may replace the status-report track: pick the track after
            track = self.fv if msg.vehicle == pair.fv else self.lv
            track.add(DrPose.of(msg))
            return True
        if isinstance(msg, StatusReport) and msg.vehicle == pair.lv:
            if not self._lv_from("report"):
                return False
            self.lv.add(DrPose(msg.t_sent, msg.north, msg.east, msg.course, msg.speed, msg.depth, msg.plan))
            return True
        if isinstance(msg, RangeMeasurement) and {msg.src, msg.dst} == {pair.fv, pair.lv}:
            self.ranges.append(msg)
            self.pending.append(msg)
            return True
        self.ignored[type(msg).__name__] += 1
        return False

    def _lv_from(self, source: str) -> bool:
        """Use the LV's full DR once any arrives; then its status reports only duplicate it."""
        if self.lv_source == "nav":
            if source == "report":
                self.ignored["StatusReport (LV DR logged)"] += 1
            return source == "nav"
        if source == "nav" and self.lv_source == "report":
            _LOG.info("%s: full DR arrived; replacing the status-report track", self.pair.lv)
            self.lv = DrTrack(self.pair.lv)
        self.lv_source = source
        return True

    def take_ready(self) -> list[RangeMeasurement]:
        """The pending ranges both tracks now cover, in time order (removed from ``pending``).

        A range arrives after its time (the reply's travel), and the FV's DR may lag
        it: it waits here until the FV's DR reaches its time.
        """
        if not self.pending:
            return []
        self.pending.sort(key=lambda r: r.t)
        n = 0
        # ready() only asks the FV's DR to reach the range's time, so the ready ones are a prefix.
        while n < len(self.pending) and self.ready(self.pending[n]):
            n += 1
        ready, self.pending = self.pending[:n], self.pending[n:]
        self.processed.extend(ready)
        return ready

    def ready(self, rng: RangeMeasurement) -> bool:
        """Whether both tracks reach the range's time (the FV's own DR must cover it)."""
        return len(self.lv) > 0 and len(self.fv) > 0 and self.fv.last_t >= rng.t

    def observation(self, rng: RangeMeasurement) -> RangeObs:
        """Both DR poses at the range's time and the range projected to the horizontal.

        Args:
            rng: A range between the pair.

        Returns:
            The observation.
        """
        fv, lv = self.fv.at(rng.t), self.lv.at(rng.t)
        dz = fv.depth - lv.depth
        horizontal = float(horizontal_range(rng.range_m, dz).range_m)
        return RangeObs(rng.t, fv, lv, rng.range_m, horizontal, rng.sigma_m, dz)

    def displacements(self, t: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """Each vehicle's DR displacement from its DR origin at ``t`` (LV first)."""
        lv, fv = self.lv.at(t), self.fv.at(t)
        lo, fo = self.lv.origin, self.fv.origin
        return (lv.north - lo.north, lv.east - lo.east), (fv.north - fo.north, fv.east - fo.east)


def prior_estimate(inputs: RelativeInputs, prior: DriftPrior, t: float | None = None) -> RelativeEstimate:
    """The estimate before (or without) any usable range: zero, with what the prior alone allows.

    The variance is the origins' offset plus each vehicle's bias and scale
    uncertainty times its distance from its DR origin: it grows without bound,
    which is how an estimate says "unobservable".

    Args:
        inputs: The tracks so far.
        prior: The prior.
        t: Time (default: the FV's newest DR time).

    Returns:
        The estimate.
    """
    var = 2.0 * prior.origin_sigma_m**2
    when = 0.0 if t is None else t
    if len(inputs.fv) and len(inputs.lv):
        when = inputs.fv.last_t if t is None else t
        scale_sigma, bias_sigma = prior.theta_sigma[:2]
        for track in (inputs.lv, inputs.fv):
            here, origin = track.at(when), track.origin
            dist = math.hypot(here.north - origin.north, here.east - origin.east)
            var += dist**2 * (bias_sigma**2 + scale_sigma**2)
    return RelativeEstimate(when, 0.0, 0.0, (var, 0.0, 0.0, var))

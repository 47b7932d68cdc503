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
from collections.abc import Iterable, Iterator, Mapping
from typing import Literal, NamedTuple

from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.models import horizontal_range
from coopnav.models.drift import DriftPrior

_LOG = logging.getLogger(__name__)
Source = Literal["nav", "report"]


class VehicleTracks(Mapping[str, DrTrack]):
    """Each vehicle's DR track: its own DR samples, or its status reports while none of its DR is in.

    A status report carries the sender's *estimated* DR position, course and
    speed (and its plan): onboard that is all the FV knows of the LV. When a
    vehicle's own DR arrives (a recovered log), the report track is replaced,
    and later reports only duplicate it.
    """

    def __init__(self, vehicles: Iterable[str] = ()) -> None:
        """Start with empty tracks for ``vehicles`` (others get one at their first sample).

        Args:
            vehicles: Vehicles whose (possibly empty) track is asked for before any sample.
        """
        self._tracks = {v: DrTrack(v) for v in vehicles}
        self._source: dict[str, Source] = {}

    def __getitem__(self, vehicle: str) -> DrTrack:
        return self._tracks[vehicle]

    def __iter__(self) -> Iterator[str]:
        return iter(self._tracks)

    def __len__(self) -> int:
        return len(self._tracks)

    def source(self, vehicle: str) -> Source | None:
        """Where a vehicle's track comes from (``None`` before any sample)."""
        return self._source.get(vehicle)

    def add_nav(self, sample: NavSample) -> None:
        """Add a vehicle's own DR sample (replacing a track made from its reports)."""
        v = sample.vehicle
        if self._source.get(v) != "nav":
            if self._source.get(v) == "report":
                _LOG.info("%s: full DR arrived; replacing the status-report track", v)
            if self._source.get(v) == "report" or v not in self._tracks:
                self._tracks[v] = DrTrack(v)
            self._source[v] = "nav"
        self._tracks[v].add(DrPose.of(sample))

    def add_report(self, report: StatusReport) -> bool:
        """Add a status report as its sender's DR, unless the sender's own DR is in.

        Returns:
            Whether it was used.
        """
        v = report.vehicle
        if self._source.get(v) == "nav":
            return False
        if v not in self._tracks:
            self._tracks[v] = DrTrack(v)
        self._source[v] = "report"
        self._tracks[v].add(DrPose.from_report(report))
        return True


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
        ranges: Ranges between the pair, in arrival order.
        pending: Ranges waiting for the FV's DR to reach their time.
        ignored: Counts of messages not about the pair, by kind.
    """

    def __init__(self, pair: Pair, tracks: VehicleTracks | None = None) -> None:
        """Start with nothing, or with tracks read already.

        Args:
            pair: The two vehicles.
            tracks: DR tracks holding both vehicles' (a fleet's, read whole), shared, not
                copied; default: empty tracks of the two.
        """
        self.pair = pair
        self.tracks = VehicleTracks((pair.fv, pair.lv)) if tracks is None else tracks
        self.ranges: list[RangeMeasurement] = []
        self.pending: list[RangeMeasurement] = []
        self.ignored: Counter[str] = Counter()

    @property
    def fv(self) -> DrTrack:
        """The FV's DR track."""
        return self.tracks[self.pair.fv]

    @property
    def lv(self) -> DrTrack:
        """The LV's DR track (its full DR if any ``NavSample`` of it arrives, else its status reports)."""
        return self.tracks[self.pair.lv]

    @property
    def lv_source(self) -> Source | None:
        """Where the LV's track comes from: ``"nav"``, ``"report"``, or ``None`` yet."""
        return self.tracks.source(self.pair.lv)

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
            self.tracks.add_nav(msg)
            return True
        if isinstance(msg, StatusReport) and msg.vehicle == pair.lv:
            if self.tracks.add_report(msg):
                return True
            self.ignored["StatusReport (LV DR logged)"] += 1
            return False
        if isinstance(msg, RangeMeasurement) and {msg.src, msg.dst} == {pair.fv, pair.lv}:
            self.ranges.append(msg)
            self.pending.append(msg)
            return True
        self.ignored[type(msg).__name__] += 1
        return False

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
        return ready

    def forget_ranges_before(self, t: float) -> None:
        """Drop the record of ranges older than ``t`` (bounded memory on a long mission)."""
        self.ranges = [r for r in self.ranges if r.t >= t]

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

    The variance is the origins' offset (the gauge's origin and the unknown
    initial offset) plus each vehicle's bias and scale uncertainty times its
    distance from its DR origin: it grows without bound, which is how an
    estimate says "unobservable". Its status is ``"prior"``: no range has
    constrained it, so it is no correction.

    Args:
        inputs: The tracks so far.
        prior: The prior.
        t: Time (default: the FV's newest DR time).

    Returns:
        The estimate.
    """
    var = prior.origin_correction_variance
    when = 0.0 if t is None else t
    if len(inputs.fv) and len(inputs.lv):
        when = inputs.fv.last_t if t is None else t
        for track in (inputs.lv, inputs.fv):
            here, origin = track.at(when), track.origin
            var += drift_variance(prior, math.hypot(here.north - origin.north, here.east - origin.east))
    return RelativeEstimate(when, 0.0, 0.0, (var, 0.0, 0.0, var), status="prior")


def drift_variance(prior: DriftPrior, displacement_m: float) -> float:
    """The variance (m^2, on each axis) one vehicle's DR error gains over a DR displacement, by the prior.

    A scale error stretches the displacement and a compass bias turns it, so each adds
    its sigma times the displacement; both are counted on both axes, which bounds the
    along- and across-track parts from above.

    Args:
        prior: The drift prior (its scale and compass bias sigmas).
        displacement_m: The straight-line DR displacement (m).

    Returns:
        The variance.
    """
    scale_sigma, bias_sigma = prior.theta_sigma[:2]
    return displacement_m**2 * (bias_sigma**2 + scale_sigma**2)

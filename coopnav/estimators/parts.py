"""The parts every estimator config is built from, with one name per quantity everywhere.

* :class:`~coopnav.models.drift.DriftPrior` (``prior``): what is known of each
  vehicle's DR error before any range: its origin, compass bias and scale.
* :class:`OdometryNoise` (``odometry``): the white DR error that grows with distance and time.
* :class:`RangeModel` (``ranges``): the range's noise and optional bias and scale unknowns.
* :class:`RobustKernel` (``robust``): the graphs' M-estimator on ranges.
* :class:`Gate` (``gate``): the filters' innovation gate.
* :class:`SolverConfig` (``solver``): which algorithm solves a graph.

Each part validates itself on construction and raises a
:class:`~coopnav.errors.ConfigError` naming the bad value and the fix. A TOML
``[estimator]`` table nests them the same way (``[estimator.odometry]``, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from scipy.special import erfcinv

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.models.robust import CAUCHY_K

Mode = Literal["batch", "isam2", "fixed-lag"]
Kernel = Literal["none", "huber", "cauchy", "tukey"]
Factorization = Literal["QR", "CHOLESKY"]
MODES: tuple[Mode, ...] = ("batch", "isam2", "fixed-lag")
KERNELS: tuple[Kernel, ...] = ("none", "huber", "cauchy", "tukey")


def _choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(f"{name}={value!r}: choose one of {', '.join(map(repr, allowed))}")


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """White DR error between two keyframes or filter steps.

    Attributes:
        along_sigma_frac: Error along track per metre travelled.
        cross_sigma_frac: Error across track per metre travelled.
        heading_walk_deg_per_sqrt_h: Random walk of the heading (compass or gyro) bias.
        report_sigma_m: Extra one-sigma (m, along and across track) on each increment of a
            track known only from status reports: between reports it is predicted along the
            reported plan, which misses the vehicle's turns and its settling onto each new
            track line. About the LV's turn radius (1.5 m/s at 12 deg/s: 7 m) over two, as
            one sigma.
    """

    along_sigma_frac: float = 0.002
    cross_sigma_frac: float = 0.001
    heading_walk_deg_per_sqrt_h: float = 0.5
    report_sigma_m: float = 1.0

    def __post_init__(self) -> None:
        validate.positive("along_sigma_frac", self.along_sigma_frac, "", limits.DISTANCE_FRACTION)
        validate.positive("cross_sigma_frac", self.cross_sigma_frac, "", limits.DISTANCE_FRACTION)
        walk = self.heading_walk_deg_per_sqrt_h
        validate.non_negative("heading_walk_deg_per_sqrt_h", walk, "deg/sqrt(h)", limits.HEADING_WALK_DEG_PER_SQRT_H)
        validate.non_negative("report_sigma_m", self.report_sigma_m, "m")


ScaleMode = Literal["auto", "off", "common", "link"]
SCALE_MODES: tuple[ScaleMode, ...] = ("auto", "off", "common", "link")
#: The separator of a link's two ends, ``"a~b"`` with the names sorted (as the graph spells a link).
LINK_SEPARATOR = "~"


def _links(name: str, links: tuple[str, ...]) -> None:
    for link in links:
        ends = link.split(LINK_SEPARATOR) if isinstance(link, str) else []
        if len(ends) != 2 or not all(ends) or sorted(ends) != ends:
            two = len(ends) == 2 and all(ends)
            fix = f"{LINK_SEPARATOR.join(sorted(ends))!r}" if two else "'a~b' (two names, sorted)"
            raise ConfigError(f"{name}: {link!r} is not a link; name it {fix}")


@dataclass(frozen=True, slots=True)
class RangeModel:
    """What a range measures: the true range, with noise and optional systematic errors.

    Attributes:
        sigma_m: One-sigma range noise (``None``: each range's own ``sigma_m``).
        bias: Estimate an additive bias per link (a transponder delay), every link's.
        bias_sigma_m: Zero-mean prior one-sigma of each link's bias.
        scale: Estimate a scale error ``s`` (measured ``(1 + s)`` times the true range: a
            sound-speed or radio time-base error): ``"off"``, ``"common"`` (one for every
            link) or ``"link"`` (one per link). ``"auto"`` (the default) is ``"off"`` unless
            the view that builds the graph resolves it (:meth:`resolved`): the fleet view
            with fixed beacons, whose known positions make a scale observable, makes it
            ``"common"``. ``True`` and ``False`` (the old spelling) read as ``"common"`` and ``"off"``.
        scale_sigma: Zero-mean prior one-sigma of each ``s``.
        bias_links: Links (``"a~b"``, names sorted) with a bias of their own even without ``bias``.
        scale_links: Links with a scale of their own (others take the common one, if any).
    """

    sigma_m: float | None = None
    bias: bool = False
    bias_sigma_m: float = 5.0
    scale: ScaleMode | bool = "auto"
    scale_sigma: float = 0.1
    bias_links: tuple[str, ...] = ()
    scale_links: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.sigma_m is not None:
            validate.positive("sigma_m", self.sigma_m, "m")
        validate.positive("bias_sigma_m", self.bias_sigma_m, "m")
        validate.in_range("scale_sigma", self.scale_sigma, 1e-9, 0.5)
        if isinstance(self.scale, bool):  # the old spelling: one common scale or none
            object.__setattr__(self, "scale", "common" if self.scale else "off")
        _choice("scale", self.scale, SCALE_MODES)
        for name in ("bias_links", "scale_links"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
            _links(name, getattr(self, name))

    def sigma(self, measured_sigma_m: float) -> float:
        """The sigma to use for a range that reports its own."""
        return self.sigma_m if self.sigma_m is not None else measured_sigma_m

    @property
    def has_unknowns(self) -> bool:
        """Whether any range bias or scale is estimated."""
        return self.bias or self.scale in ("common", "link") or bool(self.bias_links or self.scale_links)

    def resolved(self, observable: bool) -> RangeModel:
        """This model with ``scale="auto"`` decided: ``"common"`` where a view makes a scale observable, else ``"off"``.

        Args:
            observable: Whether the graph makes a common range scale observable (fixed beacons).
        """
        if self.scale != "auto":
            return self
        return replace(self, scale="common" if observable else "off")

    def biased(self, link: str) -> bool:
        """Whether a link (``"a~b"``, sorted) has a bias unknown."""
        return self.bias or link in self.bias_links

    def scale_of(self, link: str) -> str | None:
        """Which scale a link's ranges take: ``"link"`` (its own), ``"common"`` or ``None``."""
        if self.scale == "link" or link in self.scale_links:
            return "link"
        return "common" if self.scale == "common" else None


@dataclass(frozen=True, slots=True)
class InitConfig:
    """Global initialisation and its re-checks (:mod:`coopnav.estimators.hypotheses`).

    Attributes:
        min_ranges: Ranges gathered before the first placement of the LV's track: twice the
            three unknowns (shift, rotation), so one bad range cannot decide it. The factor
            graph also waits until they settle the placement
            (:mod:`coopnav.estimators.placement_gate`), or a whole ``window_ranges``.
        ambiguity_probability: A distinct placement more probable than this (posterior, from
            the cost difference) makes the estimate ``"ambiguous"``.
        recheck_every: Incremental estimators re-run the global search after this many ranges.
        window_ranges: The newest ranges each re-check uses (short enough that drift within it
            is small against the range noise, long enough to see the geometry).
        heading_step_deg: The rotation grid's step: within it Gauss-Newton reaches the minimum
            (the cost's basin in rotation is about a radian wide for ranges near the
            track's span; 5 deg is a tenth of that).
        recheck_steps: Incremental graphs spread each re-check over the updates after it falls
            due, this many of its pieces an update (one pass of the search over all its
            starts, or one placement compared: each about a millisecond), so no update pays
            for a whole search (tens of milliseconds); 0 runs each re-check whole in the
            update it falls due.
    """

    min_ranges: int = 6
    ambiguity_probability: float = 0.01
    recheck_every: int = 20
    window_ranges: int = 40
    heading_step_deg: float = 5.0
    recheck_steps: int = 8

    def __post_init__(self) -> None:
        validate.int_at_least("min_ranges", self.min_ranges, 3)
        validate.in_range("ambiguity_probability", self.ambiguity_probability, 1e-12, 0.5)
        validate.int_at_least("recheck_every", self.recheck_every, 1)
        validate.int_at_least("window_ranges", self.window_ranges, self.min_ranges)
        validate.in_range("heading_step_deg", self.heading_step_deg, 0.01, 90.0, "deg")
        validate.int_at_least("recheck_steps", self.recheck_steps, 0)


@dataclass(frozen=True, slots=True)
class RobustKernel:
    """The M-estimator on a graph's range factors.

    Attributes:
        kind: ``"none"``, ``"huber"``, ``"cauchy"`` or ``"tukey"``. Cauchy by benchmark
            (``coopnav bench kernels``): the lowest clean RMSE, and within 7 % of Tukey's
            with p = 0.4 spurious ranges. Tukey's weight vanishes beyond its width, so it
            needs a start near the answer (a batch Tukey graph finishes from the Cauchy
            minimum).
        k: Its width in range sigmas (Cauchy's 95 %-efficiency width).
    """

    kind: Kernel = "cauchy"
    k: float = CAUCHY_K

    def __post_init__(self) -> None:
        _choice("kind", self.kind, KERNELS)
        validate.positive("k", self.k, "", limits.KERNEL_WIDTH_SIGMAS)


def chi2_1_quantile(probability: float) -> float:
    """The chi-square quantile with one degree of freedom.

    ``chi2_1`` is the square of a standard normal, so the quantile ``q`` solves
    ``erfc(sqrt(q / 2)) = 1 - p``: ``q = 2 erfcinv(1 - p)^2`` (``erfcinv`` keeps
    the digits of a small tail, where gates live).

    Args:
        probability: ``p`` in ``(0, 1]``; ``1`` gives ``inf`` (no gate).

    Returns:
        The quantile.
    """
    if probability >= 1.0:
        return math.inf
    x = float(erfcinv(1.0 - probability))
    return 2.0 * x * x


@dataclass(frozen=True, slots=True)
class Gate:
    """A filter's chi-square(1) gate on each range's normalised innovation.

    Attributes:
        probability: Gate probability; ``1.0`` disables it.
        ungated_ranges: Ranges taken ungated first, while the prior is still wide.
        lockout: After this many rejections in a row the covariance is re-inflated by the
            prior's: ten genuine outliers in a row at the thesis's p = 0.4 happen once in
            1e4, so the filter is the likelier culprit.
    """

    probability: float = 0.999
    ungated_ranges: int = 3
    lockout: int = 10

    def __post_init__(self) -> None:
        validate.in_range("probability", self.probability, 0.0, 1.0)
        if self.probability <= 0.0:
            raise ConfigError(f"probability={self.probability!r} must be > 0 (1.0 disables the gate)")
        validate.int_at_least("ungated_ranges", self.ungated_ranges, 0)
        validate.int_at_least("lockout", self.lockout, 1)

    @property
    def threshold(self) -> float:
        """The largest normalised innovation squared the gate lets through (chi-square(1) quantile)."""
        return chi2_1_quantile(self.probability)


@dataclass(frozen=True, slots=True)
class SolverConfig:
    """Which algorithm solves a factor graph, each mode exactly one.

    Attributes:
        mode: ``"batch"``: Levenberg-Marquardt over every factor, re-solved at
            checkpoints while the graph is built (so new nodes start near the
            solution) and polished at the end; smoothed. ``"isam2"``: one iSAM2 update
            per range batch; filtered. ``"fixed-lag"``: iSAM2 in a window of ``lag_s``,
            older nodes marginalised; filtered.
        lag_s: The fixed-lag window (s).
        keep_history: Keep every DR sample, node and factor. ``False`` bounds memory on a
            long mission: DR samples folded into odometry factors are dropped (nothing
            between old keyframes can then be asked), in fixed-lag mode so are the nodes
            and ranges from before two windows, and the incremental modes keep no record
            of their factors beside the solver's own.
        factorization: iSAM2's: ``"QR"`` (robust to the ill-conditioning of hours of nearly
            rigid odometry without absolute anchors) or ``"CHOLESKY"`` (faster; fine when
            beacons anchor the graph).
        start_ranges: Incremental modes: the first this many ranges are solved with
            Levenberg-Marquardt before iSAM2 takes over (range-only starts are strongly
            nonlinear; GTSAM's Plaza example uses 150). 0: iSAM2 from the first range.
        update_every: Incremental modes: ranges gathered per solver update.
    """

    mode: Mode = "batch"
    lag_s: float = 600.0
    keep_history: bool = True
    factorization: Factorization = "QR"
    start_ranges: int = 0
    update_every: int = 1

    def __post_init__(self) -> None:
        _choice("mode", self.mode, MODES)
        validate.positive("lag_s", self.lag_s, "s")
        _choice("factorization", self.factorization, ("QR", "CHOLESKY"))
        validate.int_at_least("start_ranges", self.start_ranges, 0)
        validate.int_at_least("update_every", self.update_every, 1)

"""The robustness benchmark's cases: hand-built logs with an unknown start, and the bound they allow.

Each case is a 40 min log of two vehicles (1 Hz DR, a 0.5 m range every 20 s),
built the way :mod:`benchmarks.foreign_bench` builds its logs (truth path, DR
integrated by its ``integrate_dr`` with a speed scale error, a compass bias and a heading
walk), with the LV's DR origin a constant ``offset`` away from its true start:
the unknown initial offset of a dive start. Each vehicle's speed scale error and
compass bias are drawn per case from the drift prior the estimators assume
(:data:`PRIOR`, :func:`draw_drift`, seeded by the case): a NEES averaged over the
cases then follows the chi-square law the consistency goal tests, because the
cases spread over the drift (the common rotation of both compasses too) exactly
as the estimators' prior does. With one fixed drift in every case (as before:
+-0.3 %, -+2 deg, a common rotation of exactly zero) the mean NEES tested the
cases, not the estimators (raster about 0.6: the prior's across-line spread,
which the cases never drew, counted as error the estimators allowed for). The paths:

* ``straight``: both vehicles on parallel straight lines north, the FV 120 m
  abeam and 20 % slower, so their relative position slides along one line and
  the ranges fix it only up to its mirror image across that line;
* ``turning``: the LV on a gently weaving transect, the FV circling (150 m
  radius, 15 min a turn) a point 250 m to its side;
* ``raster``: the same LV, the FV sweeping 300 m legs across its track.

The spurious groups fly ``turning`` and ``raster`` with a 15 km first range, or
with 20 % of the ranges off by up to 100 m (the thesis's model,
:func:`sim.modem.spurious_error`).

The bound: :mod:`coopnav.crlb`'s Fisher information with the offset as two more
unknowns, ``c_k = c_0 + M_k theta`` (no prior on ``c_0``, the drift prior on
``theta``), through :func:`coopnav.crlb.bound_from_information`. The heading walk
is outside that model, so the CRLB-scale error adds the walk's own DR error
variance (:func:`walk_variance`): what no constant-drift correction can remove.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from benchmarks.estimator_cases import Case
from benchmarks.foreign_bench import RANGE_STAMP_S, WALK_DEG_PER_SQRT_S, integrate_dr, stream
from coopnav.crlb import bound_from_information, crlb_rmse_m, prior_information
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior, drift_matrix
from coopnav.models.range import slant_range
from sim.modem import spurious_error

DURATION_S = 2400.0
RANGE_EVERY_S = 20
RANGE_SIGMA_M = 0.5
SPEED_MPS = 1.5
OFFSETS_M = (0.0, 5.0, 20.0, 50.0, 100.0, 200.0)
BEARINGS = 8
PATHS = ("straight", "turning", "raster")
SPURIOUS_FIRST_M = 15_000.0
SPURIOUS_RATE = 0.2
SPURIOUS_MAX_M = 100.0
#: The spurious groups' paths and offsets (m; at four bearings): fewer than the offset sweep's, same reach.
SPURIOUS_PATHS = ("turning", "raster")
SPURIOUS_OFFSETS_M = (0.0, 20.0)
SPURIOUS_BEARINGS = 4
GROUPS = (*PATHS, "spurious-first", "spurious-20pct")
SEED = 12
#: The drift prior the cases draw from and the bound assumes on theta (the estimators' default).
PRIOR = DriftPrior()
#: The drift draw's own stream of a case's seed (``default_rng((seed, DRIFT_STREAM))``), apart
#: from its noise: the same seed gives the same paths' noise whether or not the drift is given.
DRIFT_STREAM = 1


@dataclass(frozen=True, slots=True)
class Drift:
    """One case's constant DR drift, per vehicle ``(LV, FV)``.

    Attributes:
        scales: Speed scale errors (DR distance over true, minus 1).
        biases_deg: Compass biases (measured minus true heading, deg).
    """

    scales: tuple[float, float]
    biases_deg: tuple[float, float]


def draw_drift(seed: int, prior: DriftPrior = PRIOR) -> Drift:
    """Each vehicle's scale error and compass bias, independent Gaussian draws with the prior's sigmas.

    Args:
        seed: The case's seed (its own stream, :data:`DRIFT_STREAM`).
        prior: The drift prior (the estimators' default).

    Returns:
        The drift.
    """
    rng = np.random.default_rng((seed, DRIFT_STREAM))
    s = rng.normal(0.0, prior.scale_error_sigma, 2)
    b = rng.normal(0.0, prior.compass_bias_sigma_deg, 2)
    return Drift((float(s[0]), float(s[1])), (float(b[0]), float(b[1])))


@dataclass(frozen=True, slots=True)
class Spec:
    """One case to build (picklable: the parallel executor ships it to a worker).

    Attributes:
        group: A key of :data:`GROUPS`.
        path: A key of :data:`PATHS`.
        offset_m: How far the LV's DR origin lies from its true start.
        bearing_deg: In which direction (from north, clockwise to east).
        seed: The case's own random numbers.
        duration_s: The log's length.
        given_drift: A drift to fly instead of the seed's draw from :data:`PRIOR` (a test of
            one mechanism at a known drift); ``None``: drawn.
    """

    group: str
    path: str
    offset_m: float
    bearing_deg: float
    seed: int
    duration_s: float = DURATION_S
    given_drift: Drift | None = None

    @property
    def drift(self) -> Drift:
        """The case's drift: the given one, else its seed's draw from the prior."""
        return self.given_drift if self.given_drift is not None else draw_drift(self.seed)

    @property
    def offset(self) -> FloatArray:
        """The LV's DR origin minus its true start, ``(north, east)`` (m)."""
        b = math.radians(self.bearing_deg)
        return self.offset_m * np.array([math.cos(b), math.sin(b)])


def _sweep(group: str, path: str, offsets: tuple[float, ...], bearings: int) -> list[tuple[str, str, float, float]]:
    """Every offset at every bearing (a zero offset once: it has no bearing)."""
    return [(group, path, r, 360.0 * k / bearings) for r in offsets for k in range(1 if r == 0.0 else bearings)]


def specs(duration_s: float = DURATION_S, bearings: int = BEARINGS, spurious_bearings: int = SPURIOUS_BEARINGS,
          offsets: tuple[float, ...] = OFFSETS_M) -> list[Spec]:  # fmt: skip
    """Every case of the benchmark, each with its own seed.

    Args:
        duration_s: Length of each log (tests shorten it).
        bearings: Bearings per non-zero offset of the offset sweep.
        spurious_bearings: Bearings per non-zero offset of the spurious groups.
        offsets: The offset sweep's offsets (m).

    Returns:
        The cases, group by group.
    """
    rows = [row for p in PATHS for row in _sweep(p, p, offsets, bearings)]
    spurious_offsets = tuple(r for r in SPURIOUS_OFFSETS_M if r in offsets) or offsets[:1]
    rows += [row for g in GROUPS[len(PATHS):] for p in SPURIOUS_PATHS
             for row in _sweep(g, p, spurious_offsets, spurious_bearings)]  # fmt: skip
    return [Spec(g, p, r, b, SEED * 1000 + i, duration_s) for i, (g, p, r, b) in enumerate(rows)]


def tracks(path: str, duration_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(t, lv, fv)`` true tracks of one path at 1 Hz.

    Args:
        path: A key of :data:`PATHS`.
        duration_s: Length (s).

    Returns:
        Times ``(n,)`` and the two ``(n, 2)`` tracks ``(north, east)``.
    """
    t = np.arange(0.0, duration_s + 1.0)
    north = SPEED_MPS * t
    if path == "straight":
        lv = np.stack([north, np.zeros_like(t)], -1)
        # Slower, so the relative position slides 0.3 m/s along the track: abeam after 1000 s.
        return t, lv, np.stack([300.0 + 0.8 * north, np.full_like(t, 120.0)], -1)
    lv = np.stack([north, 60.0 * np.sin(2.0 * math.pi * t / 1200.0)], -1)
    if path == "turning":
        w = 2.0 * math.pi / 900.0
        return t, lv, np.stack([north - 100.0 + 150.0 * np.cos(w * t), 250.0 + 150.0 * np.sin(w * t)], -1)
    sweep = np.abs((t / 400.0) % 1.0 * 2.0 - 1.0)  # 1 -> 0 -> 1: a 300 m leg each way every 200 s
    return t, lv, np.stack([north - 150.0, 100.0 + 300.0 * sweep], -1)


def walk_variance(track: FloatArray, idx: npt.NDArray[np.intp]) -> FloatArray:
    """The DR position error variance (m^2, trace) a heading walk adds by each sample ``idx``.

    With headings off by a Wiener process of density ``q`` (rad^2/s), the DR error
    at ``T`` is ``sum_j w_j J (p_T - p_j)`` (a heading step at ``j`` turns the rest of
    the path), so its variance's trace is ``q sum_{j<T} |p_T - p_j|^2`` at 1 Hz.

    Args:
        track: The true track at 1 Hz, ``(n, 2)``.
        idx: The samples to evaluate at.

    Returns:
        ``(k,)`` variances.
    """
    q = math.radians(WALK_DEG_PER_SQRT_S) ** 2
    return np.array([q * float(np.sum((track[k] - track[:k]) ** 2)) for k in idx])


def offset_bound(d: FloatArray, c_true: FloatArray, m: FloatArray, sigma: float, prior: DriftPrior) -> FloatArray:
    """The smoothing CRLB on ``c_k = c_0 + M_k theta`` with the offset ``c_0`` unknown, at every range.

    Args:
        d: FV minus LV DR position at each range, ``(K, 2)``.
        c_true: The true correction there, ``(K, 2)`` (where the Jacobians are taken).
        m: The drift matrices there, ``(K, 2, 4)``.
        sigma: The ranges' sigma (m).
        prior: The drift prior on ``theta`` (none on ``c_0``).

    Returns:
        ``(K, 2, 2)`` covariances (m^2).
    """
    g_c = slant_range(d, c_true).d_b  # d range / d c, (K, 2)
    g = np.concatenate([g_c, np.einsum("ki,kij->kj", g_c, m)], axis=-1)
    info = g.T @ g / sigma**2
    info[2:, 2:] += prior_information(prior)
    eye = np.broadcast_to(np.eye(2), (len(m), 2, 2))
    return bound_from_information(info, np.concatenate([eye, m], axis=-1))


@dataclass(frozen=True, slots=True)
class RobustCase:
    """A built case and the error scale it allows.

    Attributes:
        case: The stream, score times, true correction and offset CRLB (``case.crlb``).
        crlb_scale_m: ``sqrt(trace(CRLB) + walk variance)`` at each score time (m).
    """

    case: Case
    crlb_scale_m: FloatArray


def build(spec: Spec) -> RobustCase:
    """Build one case from its spec (deterministic in its seed).

    Args:
        spec: The case.

    Returns:
        The case and its bound.
    """
    rng = np.random.default_rng(spec.seed)
    t, lv, fv = tracks(spec.path, spec.duration_s)
    drift = spec.drift
    lv_dr, fv_dr = (integrate_dr(x, sc, bi, rng)
                    for x, sc, bi in zip((lv, fv), drift.scales, drift.biases_deg, strict=True))  # fmt: skip
    lv_dr = lv_dr + spec.offset
    idx = np.arange(RANGE_EVERY_S, t.size, RANGE_EVERY_S)
    measured = np.linalg.norm(lv[idx] - fv[idx], axis=-1) + RANGE_SIGMA_M * rng.standard_normal(idx.size)
    if spec.group == "spurious-first":
        measured[0] = SPURIOUS_FIRST_M
    elif spec.group == "spurious-20pct":
        u = rng.random((3, idx.size))
        measured = measured + spurious_error(u[0], u[1], u[2], SPURIOUS_RATE, SPURIOUS_MAX_M)
    truth = (lv[idx] - lv_dr[idx]) - (fv[idx] - fv_dr[idx])
    m = drift_matrix(lv_dr[idx] - lv_dr[0], fv_dr[idx] - fv_dr[0])
    bound = offset_bound(fv_dr[idx] - lv_dr[idx], truth, m, RANGE_SIGMA_M, PRIOR)
    scale = np.sqrt(crlb_rmse_m(bound) ** 2 + walk_variance(lv, idx) + walk_variance(fv, idx))
    case = Case(stream(t, lv_dr, fv_dr, idx, measured, RANGE_SIGMA_M), t[idx] + RANGE_STAMP_S, truth, bound)
    return RobustCase(case, scale)


def describe(spec: Spec) -> dict[str, object]:
    """A spec as result-file fields, with the drift it flew (``scales``, ``biases_deg``: LV, FV)."""
    fields = {k: v for k, v in dataclasses.asdict(spec).items() if k != "given_drift"}
    return fields | dataclasses.asdict(spec.drift)

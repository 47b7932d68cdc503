"""Which branch of the pair's multi-modal problem the graph is on, and whether another fits as well.

A range graph started from dead reckoning can settle in a wrong minimum: a
start tens of metres off, a straight run's mirror image, a ring of placements
from a few ranges. :class:`BranchGuard` keeps it honest with the global search
of :mod:`coopnav.estimators.hypotheses`:

* **Delayed start.** The pair's ranges are held back from the solver until
  there are ``init.min_ranges`` and they settle the placement
  (:mod:`coopnav.estimators.placement_gate`: not a straight run astern); the
  best rigid placement of the LV's DR track then seeds the LV's chain
  (:meth:`BranchGuard.place`).
* **Re-checks.** Every ``init.recheck_every`` ranges and at the end, the
  newest ``init.window_ranges`` ranges are searched again around the current
  solution: each distinct placement moves the LV's whole chain rigidly onto
  it, and the whole graph's error there is compared with the current one's.
  A placement better by more than the threshold below replaces the solution
  (the solver is reseeded; counted in ``switched``); one within it stays as a
  plausible alternative.
* **What the estimate says.** Plausible alternatives make the estimate
  ``"ambiguous"``, their spread added to its covariance, and so does a
  covariance too long for the range ring it lies on
  (:func:`~coopnav.estimators.ring.ring_widened`); a window whose ranges
  fit worse than their noise (its variance factor beyond its 99 % point,
  :func:`~coopnav.estimators.placement.variance_factor_bound`) makes it
  ``"inconsistent"``, its covariance scaled by that factor.

The threshold: a placement whose chi-square is ``delta`` above another's has
posterior odds ``exp(-delta / (2 f))`` against it (``f``: the window's variance
factor), so it is implausible once ``delta > 2 f ln(1 / p)`` with
``p = init.ambiguity_probability``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import gtsam
import numpy as np

from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.held import HeldPlacement, grown_placement, held_placement
from coopnav.estimators.graph.relinearize import FRACTION
from coopnav.estimators.graph.rigid import moved_part
from coopnav.estimators.graph.solvers import BatchSolver
from coopnav.estimators.hypotheses import Steps, initialise_steps, run_steps
from coopnav.estimators.inputs import RangeObs
from coopnav.estimators.placement import Initialisation, RangeWindow, variance_factor_bound
from coopnav.estimators.placement import fits as window_fits
from coopnav.estimators.placement_gate import at_least, placement_covariance, position_covariances, settled
from coopnav.estimators.ring import RingRadii, ring_widened
from coopnav.frames import FloatArray
from coopnav.messages import EstimateStatus

#: The variance factor's bound for "inconsistent": its 99 % point under the stated noise.
_CONSISTENT = 0.99


def rigid_fit(src: FloatArray, dst: FloatArray) -> Any:
    """The ``Pose2`` ``T`` minimising ``sum |T(src_k) - dst_k|^2`` (2-D Kabsch; both ``(n, 2)``)."""
    cs, cd = src.mean(0), dst.mean(0)
    a, b = src - cs, dst - cd
    angle = math.atan2(float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])), float(np.sum(a * b)))
    c, s = math.cos(angle), math.sin(angle)
    t = cd - np.array([c * cs[0] - s * cs[1], s * cs[0] + c * cs[1]])
    return gtsam.Pose2(float(t[0]), float(t[1]), angle)


def _positions(values: gtsam.Values, keys: list[int]) -> FloatArray:
    return np.array([[values.atPose2(k).x(), values.atPose2(k).y()] for k in keys], dtype=np.float64).reshape(-1, 2)


@dataclass(frozen=True, slots=True)
class Alternative:
    """A plausible other branch: the rigid move of the LV's chain onto it, and its probability."""

    move: Any
    weight: float


@dataclass(slots=True)
class _Sample:
    lv_key: int
    fv_key: int
    lv_dr: tuple[float, float]
    fv_dr: tuple[float, float]
    range_m: float
    sigma_m: float
    stated_m: float
    factor: Any = None  # the range's factor in the graph (what a stepped re-check compares on)


class _Newest(NamedTuple):
    """The newest window under some values.

    Its samples, their LV and FV node positions, the FV's DR positions, and the LV positions
    the values imply on the FV's DR (``fv + l_sol - f_sol``).
    """

    chosen: list[_Sample]
    l_sol: FloatArray
    f_sol: FloatArray
    fv: FloatArray
    lv_now: FloatArray


def _window(fv: FloatArray, lv: FloatArray, origin: FloatArray, chosen: list[_Sample]) -> RangeWindow:
    return RangeWindow(fv, lv, origin, np.array([s.range_m for s in chosen]), np.array([s.sigma_m for s in chosen]))


def _dr_window(chosen: list[_Sample], lv_origin: tuple[float, float]) -> RangeWindow:
    """The samples' window at their DR positions (the held ranges, before any placement)."""
    fv, lv = np.array([s.fv_dr for s in chosen]), np.array([s.lv_dr for s in chosen])
    return _window(fv, lv, np.array(lv_origin), chosen)


@dataclass(slots=True)
class BranchGuard:
    """The pair graph's branch keeper (module docstring).

    Attributes:
        config: The graph's settings.
        samples: Every range in the graph with its nodes and DR positions.
        placed: Whether the delayed start has seeded the LV's chain.
        alternatives: The plausible other branches after the last check.
        variance_factor: The last window's.
        switched: Times a re-check moved the solution to a better branch.
        checks: Searches run.
        fits: Whether the current solution fitted the last re-check's window.
        held: While the delayed start holds the ranges back, the newest search of them
            (:mod:`~coopnav.estimators.graph.held`), what the estimate is meanwhile.
        unsettled: When no range so far has settled the placement
            (:mod:`~coopnav.estimators.placement_gate` on every range in, about the solution
            at the last re-check): the ``(u_n, u_e, phi)`` covariance they and the prior
            leave, and the pivot; the estimate claims no less (:meth:`widen`).
    """

    config: GraphConfig
    samples: list[_Sample] = field(default_factory=list)
    placed: bool = False
    alternatives: tuple[Alternative, ...] = ()
    variance_factor: float = 1.0
    switched: int = 0
    checks: int = 0
    fits: bool = True
    _since_check: int = 0
    radii: RingRadii = field(default_factory=RingRadii)
    held: HeldPlacement | None = None
    unsettled: tuple[FloatArray, FloatArray] | None = None

    def record(self, obs: RangeObs, lv_key: int, fv_key: int, factor: Any = None) -> None:
        """Note a range that joined the graph (``factor``: its factor there, for :meth:`check_steps`)."""
        pair = self.config.pair
        sigma = self.config.range_sigma((pair.lv, pair.fv), obs.sigma_m)
        self.samples.append(_Sample(lv_key, fv_key, (obs.lv.north, obs.lv.east), (obs.fv.north, obs.fv.east),
                                    obs.horizontal_m, sigma, obs.sigma_m, factor))  # fmt: skip
        self.radii.add(obs.t, obs.horizontal_m)
        self._since_check += 1

    def renoise(self, config: GraphConfig) -> None:
        """Take another config's range sigmas (a calibrated one) for every sample."""
        self.config = config
        pair = config.pair
        for s in self.samples:
            s.sigma_m = config.range_sigma((pair.lv, pair.fv), s.stated_m)

    def ready(self, lv_origin: Callable[[], tuple[float, float]]) -> bool:
        """Whether the ranges in settle the delayed start (:mod:`coopnav.estimators.placement_gate`).

        At least ``init.min_ranges``, and the placement settled by them; a full window
        (``init.window_ranges``) places from what it has, since more of a straight run
        would not settle it either.

        Args:
            lv_origin: Gives the LV's DR origin; asked only once there are ranges (and so an
                LV track) to judge.
        """
        init = self.config.init
        n = len(self.samples)
        if n < init.min_ranges:
            return False
        if n >= init.window_ranges:
            return True
        return settled(_dr_window(self.samples, lv_origin()), self.config.prior, FRACTION)

    def hold_steps(self, lv_origin: tuple[float, float]) -> Steps[HeldPlacement]:
        """Search the held ranges (stepped) for the estimate while the start holds (graph.held).

        Args:
            lv_origin: The LV's DR origin.
        """
        return held_placement(self._held_window(lv_origin), self.config.prior, self.config.init, self.config.robust.k)

    def grow_held(self, held: HeldPlacement, lv_origin: tuple[float, float]) -> None:
        """Make :attr:`held` ``held`` (a search's) refined on the held ranges now, on the branch reported so far."""
        cfg = self.config
        was = None if self.held is None else self.held.placement
        self.held = grown_placement(held, self._held_window(lv_origin), cfg.prior, cfg.init, cfg.robust.k, was)

    def _held_window(self, lv_origin: tuple[float, float]) -> RangeWindow:
        return _dr_window(self.samples[: self.config.init.window_ranges], lv_origin)

    @property
    def due(self) -> bool:
        """Whether a re-check is due."""
        return self.placed and self._since_check >= self.config.init.recheck_every

    @property
    def _threshold(self) -> float:
        return 2.0 * self.variance_factor * math.log(1.0 / self.config.init.ambiguity_probability)

    @property
    def inconsistent(self) -> bool:
        """Whether the last window's ranges fit worse than their noise allows."""
        n = min(len(self.samples), self.config.init.window_ranges)
        return self.variance_factor > variance_factor_bound(n, _CONSISTENT)

    def _search(
        self, fv: FloatArray, lv: FloatArray, origin: FloatArray, chosen: list[_Sample]
    ) -> tuple[Initialisation, RangeWindow]:
        return run_steps(self._search_steps(fv, lv, origin, chosen))

    def _search_steps(
        self, fv: FloatArray, lv: FloatArray, origin: FloatArray, chosen: list[_Sample]
    ) -> Steps[tuple[Initialisation, RangeWindow]]:
        window = _window(fv, lv, origin, chosen)
        self.checks += 1
        self._since_check = 0
        init = yield from initialise_steps(window, self.config.prior, self.config.init, self.config.robust.k)
        self.variance_factor = init.variance_factor
        return init, window

    def place(self, core: PoseGraph, lv: str, lv_origin: tuple[float, float]) -> None:
        """The delayed start: move the held LV chain onto the best placement of the first ranges."""
        chosen = self.samples[: self.config.init.window_ranges]
        fv = np.array([s.fv_dr for s in chosen])
        lv_dr = np.array([s.lv_dr for s in chosen])
        init, _ = self._search(fv, lv_dr, np.array(lv_origin), chosen)
        best = np.array([init.best.correction(p) + p for p in lv_dr])
        move = rigid_fit(lv_dr, best)
        held = core.held
        for key in core.chains[lv].keys:
            if held.exists(key):
                held.update(key, move.compose(held.atPose2(key)))
        alts = []
        for h, w in zip(init.hypotheses[1:], init.weights[1:], strict=True):
            if w > self.config.init.ambiguity_probability:
                alts.append(Alternative(rigid_fit(best, np.array([h.correction(p) + p for p in lv_dr])), w))
        self.alternatives = tuple(alts)
        self.placed = True
        self.held = None

    def _newest(self, values: gtsam.Values) -> _Newest | None:
        """The newest window's samples with both nodes in ``values``, and where ``values`` put them."""
        chosen = self.samples[-self.config.init.window_ranges :]
        chosen = [s for s in chosen if values.exists(s.lv_key) and values.exists(s.fv_key)]
        if len(chosen) < self.config.init.min_ranges:
            return None
        l_sol = _positions(values, [s.lv_key for s in chosen])
        f_sol = _positions(values, [s.fv_key for s in chosen])
        fv = np.array([s.fv_dr for s in chosen])
        # The current solution as a placement: its relative track, placed on the FV's DR.
        return _Newest(chosen, l_sol, f_sol, fv, fv + (l_sol - f_sol))

    def fit_now(self, values: gtsam.Values) -> bool:
        """Whether ``values`` fit the newest window's ranges at the last search's variance factor (no search)."""
        n = self._newest(values)
        if n is None:
            return True
        window = _window(n.fv, n.lv_now, n.lv_now[0].copy(), n.chosen)
        return window_fits(window, 1.0 - _CONSISTENT, self.variance_factor, self.config.robust.k)

    def check(self, core: PoseGraph, lv: str, values: gtsam.Values, *, resolve: bool = False) -> gtsam.Values | None:
        """Search the newest window around ``values``; the better branch's values if one wins.

        Args:
            core: The graph.
            lv: The LV's name (its chain is the one moved).
            values: The current values of every variable.
            resolve: Minimise the graph from each competitive alternative before comparing
                (the end of a log), rather than compare the moved values as they are.

        Returns:
            The values of a branch better than the current one by more than the threshold, or ``None``.
        """
        newest = self._newest(values)
        if newest is None:
            return None
        chosen, l_sol, f_sol, fv, lv_now = newest
        # Search around the current solution.
        init, window = self._search(fv, lv_now, lv_now[0].copy(), chosen)
        # Move only a solution the window's ranges reject: one that fits them (a point on a
        # straight run's ring, say) is a branch as good as any the window can offer.
        fits = window_fits(window, 1.0 - _CONSISTENT, self.variance_factor, self.config.robust.k)
        self.fits = fits
        self._settle(core, values)
        graph = core.comparable()  # built once: a fixed-lag window's is filtered from its factors
        base = float(graph.error(values))
        current = init.unmoved()
        found: list[tuple[float, Any, gtsam.Values]] = []
        p_min = self.config.init.ambiguity_probability
        for i, (h, w) in enumerate(zip(init.hypotheses, init.weights, strict=True)):
            if i == current or (fits and w <= p_min):
                # The current branch itself; or one the window already rules out, while a
                # solution that fits its window cannot be moved: skip the whole-graph
                # evaluation (each one copies every variable).
                continue
            placed = np.array([h.correction(p) + p for p in lv_now])
            move = rigid_fit(l_sol, f_sol + (placed - fv))
            moved = core.turned(values, lv, move)
            delta = 2.0 * (float(graph.error(moved)) - base)
            if resolve and delta < 10.0 * self._threshold and isinstance(core.solver, BatchSolver):
                # The end of a log: let a competitive branch reach its own minimum before comparing.
                moved = core.solver.minimum(moved)
                delta = 2.0 * (float(graph.error(moved)) - base)
            found.append((delta, move, moved))
        won = self._decide(found, fits, init, current)
        return None if won is None else won[2]

    def check_steps(self, core: PoseGraph, lv: str, values: gtsam.Values) -> Steps[Any | None]:
        """:meth:`check` (not ``resolve``) in pieces: the search a step at a time, then one placement at a time.

        Each placement is compared on the factors a rigid move of the LV's chain changes
        (:func:`~coopnav.estimators.graph.rigid.moved_part`): every other factor keeps its
        error, so the difference is the whole graph's without evaluating all of it.

        Args:
            core: The graph.
            lv: The LV's name.
            values: The current values of every variable the newest window and the compared
                factors hold (a snapshot: the graph moves on while the steps run).

        Returns:
            The rigid move (a ``Pose2``) of the LV's chain onto a better branch, or ``None``.
        """
        newest = self._newest(values)
        if newest is None:
            return None
        chosen, l_sol, f_sol, fv, lv_now = newest
        # The compared factors as the solver holds them now, before the graph moves on.
        part = moved_part(core, lv, ((s.lv_key, s.factor) for s in reversed(self.samples)), core.solver.solution(),
                          values)  # fmt: skip
        # The ranges that left a fixed-lag window are never compared again: let their factors go.
        for i in range(len(self.samples) - part.ranges - 1, -1, -1):
            if self.samples[i].factor is None:
                break
            self.samples[i].factor = None
        init, window = yield from self._search_steps(fv, lv_now, lv_now[0].copy(), chosen)
        fits = window_fits(window, 1.0 - _CONSISTENT, self.variance_factor, self.config.robust.k)
        self.fits = fits
        self._settle(core, values)
        current = init.unmoved()
        found: list[tuple[float, Any, Any]] = []
        p_min = self.config.init.ambiguity_probability
        for i, (h, w) in enumerate(zip(init.hypotheses, init.weights, strict=True)):
            if i == current or (fits and w <= p_min):
                continue  # as in check
            placed = np.array([h.correction(p) + p for p in lv_now])
            move = rigid_fit(l_sol, f_sol + (placed - fv))
            found.append((part.delta(move), move, None))
            yield
        won = self._decide(found, fits, init, current)
        return None if won is None else won[1]

    def _settle(self, core: PoseGraph, values: gtsam.Values) -> None:
        """Note whether the ranges so far settle the placement about the current solution (:attr:`unsettled`).

        While none has (a straight run: the position along the range ring is the prior's), no
        graph knows more along that direction than all its ranges and the prior. A fixed-lag
        window's marginals, each linearised where the estimate then sat on the ring, claimed
        more (straight-run: a 10 m sigma for a 35 m error). Every range, not the re-check's
        window: a window of a turning log may not settle it while its history has
        (ugv-low-noise: 40 s of ranges in a 40 m yard). Linearised at the solution (each
        node's last estimate), not at the DR: DR tracks that drift apart turn their lines
        of sight where the true ones hold still.
        """
        lv_pos, fv_pos, kept = [], [], []
        for s in self.samples:
            ends = [
                values.atPose2(k) if values.exists(k) else core.solver.marginalised(k) for k in (s.lv_key, s.fv_key)
            ]
            if ends[0] is not None and ends[1] is not None:
                lv_pos.append((ends[0].x(), ends[0].y()))
                fv_pos.append((ends[1].x(), ends[1].y()))
                kept.append(s)
        if len(kept) < self.config.init.min_ranges:
            return
        fv = np.array([s.fv_dr for s in kept])
        lv = fv + (np.array(lv_pos) - np.array(fv_pos))
        every = _window(fv, lv, lv[0].copy(), kept)
        if settled(every, self.config.prior, FRACTION):
            self.unsettled = None
            return
        self.unsettled = (placement_covariance(every, self.config.prior) * self.variance_factor, every.origin)

    def _decide(
        self, found: list[tuple[float, Any, Any]], fits: bool, init: Initialisation, current: int | None
    ) -> tuple[float, Any, Any] | None:
        """The winning ``(delta, move, moved values)`` of a check's placements, or ``None`` (the alternatives kept)."""
        found.sort(key=lambda f: f[0])
        p_min = self.config.init.ambiguity_probability
        # Rejected by its window: it does not fit the ranges, or (when no rigid placement fits
        # them at the stated noise, so the variance factor is inflated and every placement
        # "fits" at it) another placement is so much better that the current one is implausible.
        # The latter: a wrong branch whose odometry scale unknowns bent it onto its newest
        # ranges (variance factor 49; the right branch 1,900 better on the whole graph).
        # And the current one is no minimum of its window at all (``current`` None: every minimum
        # lies beyond one minimum's reach of it): a state the search cannot even place as it is
        # (the latency test's wrong branch forced a quarter in: variance factor 41-118, so it
        # "fitted" at it, the right branch 1,976-3,161 better on the graph, never taken).
        rejected = not fits or current is None or init.weights[current] <= p_min
        if found and found[0][0] < -self._threshold and rejected:
            self.switched += 1
            self.alternatives = ()
            return found[0]
        odds = [(math.exp(-max(d, 0.0) / (2.0 * self.variance_factor)), m) for d, m, _ in found]
        total = 1.0 + sum(o for o, _ in odds)
        self.alternatives = tuple(Alternative(m, o / total) for o, m in odds if o / total > p_min)
        return None

    def widen(self, cov: FloatArray, lv_position: FloatArray, t: float) -> tuple[FloatArray, EstimateStatus]:
        """The estimate's covariance and status given the branches and the ring (module docstring).

        Args:
            cov: The graph's 2x2 covariance of the correction.
            lv_position: The LV's estimated position then (what an alternative moves).
            t: Its time (the ring's radius is the range then).

        Returns:
            ``(covariance, status)``.
        """
        status: EstimateStatus = "ok"
        if self.unsettled is not None:  # before the ring's bend: it is along this floor that the ring bends
            floor, origin = self.unsettled
            arm = np.asarray(lv_position, dtype=np.float64) - origin
            cov = at_least(cov, position_covariances(floor, arm[None])[0])
            status = "ambiguous"
        out, bent = ring_widened(cov, self.radii.at(t))
        if bent:
            status = "ambiguous"
        if self.inconsistent:
            out = out * self.variance_factor
            status = "inconsistent"
        if self.alternatives:
            kept = 1.0 - sum(a.weight for a in self.alternatives)
            out = out * kept
            own = out.copy()
            for a in self.alternatives:
                moved = a.move.transformFrom(np.asarray(lv_position, dtype=np.float64))
                d = np.asarray(moved, dtype=np.float64) - lv_position
                out = out + a.weight * (own + np.outer(d, d))
            status = "ambiguous"
        return out, status

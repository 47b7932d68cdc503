"""The fleet graph's odometry scale unknowns: its batch finds them in a joint solve at its end.

The fleet of ``test_fleet_graph`` with each vehicle's DR distance reading long or
short by its own scale error and seeded white range noise. The fleet never
calibrates its batch, so with ``scale_unknown="auto"`` its batch (the scales held
while built, found in one joint solve at its end) and iSAM2 (the scales unknowns
throughout) solve one graph: both recover each scale within its own posterior
sigma, and agree with each other far inside it.
"""

from __future__ import annotations

import math

import pytest
from test_fleet_graph import BEACONS, Fleet, solve, stream, worst_error
from tolerances import Z_MONTE_CARLO

from coopnav.estimators.graph import FleetGraph
from coopnav.estimators.parts import RangeModel, SolverConfig

#: Each vehicle's DR scale error: 1 % long, 0.5 % short, none (five, 2.5 and 0 prior sigmas of 0.2 %).
SCALES = {"v1": 0.01, "v2": -0.005, "v3": 0.0}
NOISE_M = 0.1
FLEET = Fleet(dr_scale=SCALES, noise_m=NOISE_M, seed=11)


@pytest.fixture(scope="module")
def graphs() -> dict[str, FleetGraph]:
    msgs, _ = stream(FLEET)
    batch, isam2 = SolverConfig(mode="batch"), SolverConfig(mode="isam2", update_every=10)
    return {"batch": solve(msgs, batch, scale_unknown="auto"), "isam2": solve(msgs, isam2, scale_unknown="auto"),
            "held": solve(msgs, batch)}  # fmt: skip


def test_the_batch_recovers_each_vehicles_scale_within_its_sigma(graphs: dict[str, FleetGraph]) -> None:
    got = graphs["batch"].odometry_scales()
    assert set(got) == set(SCALES)
    prior = graphs["batch"].config.prior.scale_error_sigma
    for vehicle, (s, sigma) in got.items():
        # The ranges inform every scale beyond its prior (0.2 %; measured 0.046-0.054 %).
        assert sigma < prior / 2.0
        assert abs(s - SCALES[vehicle]) <= Z_MONTE_CARLO * sigma


def test_batch_and_isam2_solve_one_problem(graphs: dict[str, FleetGraph]) -> None:
    batch, isam2 = graphs["batch"].odometry_scales(), graphs["isam2"].odometry_scales()
    # Both polished to the minimum of the same graph: their difference is the stopping rule's, far inside sigma.
    for vehicle, (s, sigma) in batch.items():
        assert abs(s - isam2[vehicle][0]) <= 0.01 * sigma


def test_holding_the_scales_leaves_their_bend_in_the_tracks(graphs: dict[str, FleetGraph]) -> None:
    _, truth = stream(FLEET)
    assert graphs["held"].odometry_scales() == {}
    free, held = worst_error(graphs["batch"], truth), worst_error(graphs["held"], truth)
    # Held at zero, v1's 1 % over some 150 m of DR is bent into its track and its ranges; free, only noise is left.
    assert held > 3.0 * free


def test_the_batch_takes_the_scales_as_its_own(graphs: dict[str, FleetGraph]) -> None:
    batch = graphs["batch"]
    found = batch.odometry_scales()
    # Held at them, its poses are the joint minimum's (as a calibration's scales are taken) ...
    assert batch.config.odometry_scale == {v: s for v, (s, _) in found.items()}
    assert set(BEACONS) <= set(batch.config.beacons)
    # ... and a second finalize solves the same joint problem again (its priors are about the stated 0).
    batch.finalize()
    for vehicle, (s, sigma) in batch.odometry_scales().items():
        assert abs(s - found[vehicle][0]) <= 0.01 * sigma


#: The same fleet whose ranges also read 2 % long (a sound-speed error): a range scale unknown as well.
RANGE_SCALE = 0.02
FLEET_BOTH = Fleet(dr_scale=SCALES, scale=RANGE_SCALE, noise_m=NOISE_M, seed=12)


def test_with_a_range_scale_too_batch_and_isam2_solve_one_problem() -> None:
    # The batch's joint solve folds the range scale into built-in factors for its Levenberg-Marquardt
    # stage (folds.folded_ranges) and frees it again in the Gauss-Newton steps: it must reach
    # the joint minimum iSAM2 polishes to, with the range scale a custom factor throughout.
    msgs, _ = stream(FLEET_BOTH)
    ranges = RangeModel(scale="common")
    got = {mode: solve(msgs, solver, ranges, scale_unknown="auto")
           for mode, solver in (("batch", SolverConfig(mode="batch")),
                                ("isam2", SolverConfig(mode="isam2", update_every=10)))}  # fmt: skip
    batch, isam2 = got["batch"], got["isam2"]
    scale, sigma = batch.result().range_scale, batch.unknown_sigmas()["range_scale"]
    assert scale is not None
    assert abs(scale - RANGE_SCALE) <= Z_MONTE_CARLO * sigma
    assert abs(scale - (isam2.result().range_scale or math.nan)) <= 0.01 * sigma
    for vehicle, (s, s_sigma) in batch.odometry_scales().items():
        assert abs(s - SCALES[vehicle]) <= Z_MONTE_CARLO * s_sigma
        assert abs(s - isam2.odometry_scales()[vehicle][0]) <= 0.01 * s_sigma


def test_the_batch_calibrates_with_beacons_and_keeps_the_stated_noise_without() -> None:
    # Beacons are a length standard: the batch calibrates its noise on the log (as the pair batch does).
    msgs, _ = stream(FLEET)
    graph = solve(msgs, SolverConfig(mode="batch"), scale_unknown="auto", calibrate="auto")
    assert graph.calibrates
    cal = graph.calibration
    assert cal is not None
    ranges = {n: e for n, e in cal.estimates.items() if n.startswith("range_sigma.")}
    assert ranges
    for name, e in ranges.items():
        # The ranges' white noise is the stated NOISE_M: each link's sigma comes back within its own SE.
        assert abs(e.value - NOISE_M) <= Z_MONTE_CARLO * e.sigma, name
    for vehicle, (s, sigma) in graph.odometry_scales().items():
        assert abs(s - SCALES[vehicle]) <= Z_MONTE_CARLO * sigma
    # Without beacons nothing is a length standard: the stated noise is kept (FleetGraph.calibrates).
    alone, _ = stream(Fleet(dr_scale=SCALES, noise_m=NOISE_M, seed=11, beacons=False))
    held = solve(alone, SolverConfig(mode="batch"), scale_unknown="auto", calibrate="auto")
    assert not held.calibrates
    assert held.calibration is None

"""Per-link range unknowns on request (``ranges.bias_links``, ``ranges.scale_links``, ``scale="link"``).

The fleet of ``test_fleet_graph`` with seeded white range noise, a common scale on
most links, two links with a scale of their own and one with a bias: the graph
recovers each within the noise (its own posterior sigma, a CRLB at the solution).
"""

from __future__ import annotations

import pytest
from test_fleet_graph import Fleet, solve, stream
from tolerances import Z_MONTE_CARLO

from coopnav.errors import ConfigError
from coopnav.estimators.graph import FleetGraph
from coopnav.estimators.graph.factors import link_name
from coopnav.estimators.graph.keys import SCALE, scale_name
from coopnav.estimators.parts import RangeModel, SolverConfig

COMMON = 0.02
OWN = {link_name("v2", "b1"): 0.05, link_name("v1", "v3"): -0.01}
BIAS = {link_name("v1", "b0"): 1.0}
NOISE_M = 0.1
RANGES = RangeModel(scale="common", scale_links=tuple(OWN), bias_links=tuple(BIAS))


@pytest.fixture(scope="module")
def fleets() -> tuple[FleetGraph, FleetGraph]:
    msgs, _ = stream(Fleet(scale=COMMON, link_scale=OWN, bias_m=BIAS, noise_m=NOISE_M, seed=7))
    return (solve(msgs, SolverConfig(mode="batch"), RANGES),
            solve(msgs, SolverConfig(mode="isam2", update_every=10), RANGES))  # fmt: skip


def test_each_requested_unknown_is_recovered(fleets: tuple[FleetGraph, FleetGraph]) -> None:
    batch, _ = fleets
    got, sigmas = batch.result(), batch.unknown_sigmas()
    assert set(got.link_scales) == set(OWN)
    assert set(got.biases_m) == set(BIAS)
    assert got.range_scale is not None
    assert abs(got.range_scale - COMMON) <= Z_MONTE_CARLO * sigmas[SCALE]
    for link, s in OWN.items():
        assert abs(got.link_scales[link] - s) <= Z_MONTE_CARLO * sigmas[scale_name(link)]
    for link, b in BIAS.items():
        assert abs(got.biases_m[link] - b) <= Z_MONTE_CARLO * sigmas[link]
    # The sigmas are the noise's, not the priors' (0.1 and 5 m): the log sees every unknown.
    assert max(sigmas[scale_name(k)] for k in OWN) < 0.01
    assert sigmas[link_name("v1", "b0")] < 0.5


def test_incremental_agrees_with_batch(fleets: tuple[FleetGraph, FleetGraph]) -> None:
    # iSAM2 keeps the CustomFactor; both minimise the same graph, so they agree far inside the noise.
    batch, isam2 = fleets
    a, b, sigmas = batch.result(), isam2.result(), batch.unknown_sigmas()
    assert a.range_scale is not None
    assert b.range_scale is not None
    assert abs(a.range_scale - b.range_scale) <= 0.01 * sigmas[SCALE]
    for link in OWN:
        assert abs(a.link_scales[link] - b.link_scales[link]) <= 0.01 * sigmas[scale_name(link)]


def test_scale_spellings() -> None:
    assert RangeModel(scale=True).scale == "common"
    assert RangeModel(scale=False).scale == "off"
    # "auto" holds the scale until a view resolves it (the fleet view: "common" with beacons).
    assert RangeModel().scale == "auto"
    assert RangeModel().scale_of("a~b") is None
    assert not RangeModel().has_unknowns
    assert RangeModel().resolved(observable=True).scale == "common"
    assert RangeModel().resolved(observable=False).scale == "off"
    assert RangeModel(scale="off").resolved(observable=True).scale == "off"
    assert RangeModel(scale="link").scale_of("a~b") == "link"
    assert RangeModel(scale="common", scale_links=("a~b",)).scale_of("a~c") == "common"
    assert RangeModel(bias_links=("a~b",)).biased("a~b")
    assert not RangeModel(bias_links=("a~b",)).biased("a~c")
    with pytest.raises(ConfigError, match=r"scale='per-link': choose one of 'auto', 'off', 'common', 'link'"):
        RangeModel(scale="per-link")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"bias_links: 'b~a' is not a link; name it 'a~b'"):
        RangeModel(bias_links=("b~a",))

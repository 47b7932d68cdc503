"""Tests for coopnav.datasets.plaza: the quirk facts, the DR integration, the stream, rejections."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import pytest
import scipy.io

from coopnav.datasets import PlazaData, load_plaza, plaza_from_arrays
from coopnav.datasets.plaza import data_dir, integrate_dr
from coopnav.errors import LogFormatError
from coopnav.frames import wrap_angle
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement


@pytest.fixture(scope="module")
def plaza1() -> PlazaData:
    return load_plaza("plaza1")


@pytest.fixture(scope="module")
def plaza2() -> PlazaData:
    return load_plaza("plaza2")


@functools.cache
def raw(stem: str) -> dict[str, np.ndarray]:
    mat = scipy.io.loadmat(str(data_dir() / f"{stem}_.mat"))
    return {
        "dr": np.loadtxt(data_dir() / f"{stem}_DR.txt"),
        "td": np.loadtxt(data_dir() / f"{stem}_TD.txt"),
        **{k: np.asarray(mat[k]) for k in ("GT", "DRp", "TL")},
    }


def kinds(data: PlazaData, kind: type) -> list[Any]:
    return [m for m in data.messages if isinstance(m, kind)]


def test_row_counts_and_stream(plaza1: PlazaData, plaza2: PlazaData) -> None:
    for data, dr_rows, td_rows in ((plaza1, 9657, 3529), (plaza2, 4090, 1816)):
        assert len(data.dr) == len(data.truth) == dr_rows + 1  # the GT start pose, then one sample per increment
        assert data.quirks.td_rows == td_rows
        assert len(kinds(data, NavSample)) == dr_rows + 1
        assert len(kinds(data, GroundTruth)) == dr_rows + 1
        assert len(kinds(data, RangeMeasurement)) == data.quirks.ranges_kept == td_rows
        times = [m.t for m in data.messages]  # type: ignore[union-attr]
        assert times == sorted(times)
        assert set(data.beacons) == {"beacon0", "beacon1", "beacon5", "beacon6"}
        assert {r.dst for r in kinds(data, RangeMeasurement)} == set(data.beacons)


def test_quirk1_plaza1_ranges_sorted(plaza1: PlazaData, plaza2: PlazaData, caplog: pytest.LogCaptureFixture) -> None:
    td = raw("Plaza1")["td"]
    jumps = np.diff(td[:, 0])[np.diff(td[:, 0]) < 0]
    np.testing.assert_allclose(jumps, [-64.375, -50.125], atol=1e-3)
    assert len(np.unique(td, axis=0)) == len(td)
    assert plaza1.quirks.td_backward_jumps == 2
    assert plaza1.quirks.td_rows_moved == 425
    assert plaza2.quirks.td_backward_jumps == plaza2.quirks.td_rows_moved == 0
    with caplog.at_level("WARNING"):
        load_plaza("plaza1", max_rows=10)
    assert "backward time jumps" in caplog.text


def test_quirk2_plaza1_gt_heading_is_dr(plaza1: PlazaData, plaza2: PlazaData) -> None:
    r = raw("Plaza1")
    assert np.array_equal(r["GT"][:, 3], r["DRp"][:, 3])
    assert not plaza1.quirks.gt_heading_is_truth
    assert plaza2.quirks.gt_heading_is_truth


def test_quirk3_dr_recomputed_not_drp(plaza1: PlazaData, plaza2: PlazaData) -> None:
    assert plaza1.quirks.drp_max_deviation_m == pytest.approx(42.02, abs=0.01)
    assert not plaza1.quirks.drp_consistent
    assert plaza2.quirks.drp_max_deviation_m < 0.45
    assert plaza2.quirks.drp_consistent
    # DR starts at the GT start pose.
    for data in (plaza1, plaza2):
        np.testing.assert_allclose(data.dr.positions[0], data.truth.positions[0])


def test_quirk4_plaza2_start_heading_offset_by_pi(plaza1: PlazaData, plaza2: PlazaData) -> None:
    assert plaza2.quirks.start_heading_offset_rad == pytest.approx(math.pi)
    # GTSAM's own example starts at Pose2(-34.2086, 45.3008, pi - 2.0211).
    assert plaza2.quirks.start_heading_rad == pytest.approx(math.pi - 2.021089, abs=1e-6)
    assert plaza1.quirks.start_heading_offset_rad == 0.0
    # The least-squares start heading over the first metres is near the chosen one (not pi away).
    for data in (plaza1, plaza2):
        q = data.quirks
        assert abs(float(wrap_angle(q.start_heading_fit_rad - q.start_heading_rad))) < 0.2
    # Plaza2's GT headings, turned into the DR frame, equal the DR heading at t0.
    assert plaza2.truth.heading[0] == pytest.approx(float(wrap_angle(plaza2.dr.heading[0])))


def test_quirk5_ranges_long(plaza1: PlazaData, plaza2: PlazaData) -> None:
    assert plaza1.quirks.range_residual_median_m == pytest.approx(2.84, abs=0.01)
    assert plaza2.quirks.range_residual_median_m == pytest.approx(2.80, abs=0.01)
    for data in (plaza1, plaza2):
        medians = list(data.quirks.range_residual_median_by_beacon_m.values())
        assert len(medians) == 4
        assert min(medians) >= 1.9
        assert max(medians) <= 3.72
        # A scale of ~6.5 % explains the residual better than any constant.
        assert data.quirks.range_scale_fit == pytest.approx(0.0655, abs=0.001)
        assert data.quirks.range_residual_sigma_m < 0.55


def test_quirk6_plaza2_range_before_first_increment_kept(plaza1: PlazaData, plaza2: PlazaData) -> None:
    r = raw("Plaza2")
    assert int(np.sum(r["td"][:, 0] < r["dr"][0, 0])) == 1
    assert plaza2.quirks.ranges_before_first_increment == 1
    assert plaza2.quirks.ranges_dropped_outside_dr == 0
    assert plaza1.quirks.ranges_before_first_increment == 0
    first = kinds(plaza2, RangeMeasurement)[0]
    assert plaza2.dr.t[0] <= first.t < plaza2.dr.t[1]


def test_dr_reproduces_the_datasets_integration(plaza1: PlazaData, plaza2: PlazaData) -> None:
    for data, stem in ((plaza1, "Plaza1"), (plaza2, "Plaza2")):
        drp = raw(stem)["DRp"]
        # The heading is DRp's to float precision (its own integration).
        assert float(np.max(np.abs(wrap_angle(data.dr.heading - drp[:, 3])))) < 1e-9
    # A plain loop of x += d cos th; y += d sin th; th += dth gives the same track.
    r = raw("Plaza2")
    x, y, th = r["GT"][0, 1], r["GT"][0, 2], math.pi + r["GT"][0, 3]
    for _, d, dth in r["dr"][:200]:
        x, y, th = x + d * math.cos(th), y + d * math.sin(th), th + dth
    np.testing.assert_allclose(plaza2.dr.positions[200], [x, y], atol=1e-9)
    end = integrate_dr((0.0, 0.0, 0.0), np.array([[1.0, math.pi / 2], [1.0, 0.0]]))[-1]
    assert end == pytest.approx([1, 1, math.pi / 2])


def test_nav_samples_carry_the_step_speed(plaza2: PlazaData) -> None:
    nav = kinds(plaza2, NavSample)
    r = raw("Plaza2")["dr"]
    assert nav[5].speed == pytest.approx(r[4, 1] / (r[4, 0] - r[3, 0]))


def test_bad_ranges_rejected_and_counted() -> None:
    r = raw("Plaza2")
    td = r["td"][:50].copy()  # raw() is cached: edit copies only
    td[1, 3] = np.nan
    td[2, 3] = -1.0
    td[3, 3] = 1e4
    td[4, 2] = 9
    td[5, 0] = r["GT"][0, 0] - 1.0  # before the start pose
    data = plaza_from_arrays("plaza2", r["dr"], td, r["GT"], r["DRp"], r["TL"])
    assert data.quirks.ranges_rejected == {"nan": 1, "negative": 1, "absurd": 1, "unknown_beacon": 1}
    assert data.quirks.ranges_dropped_outside_dr == 1
    assert data.quirks.ranges_kept == 45


def test_truncated_load_and_errors() -> None:
    short = load_plaza("plaza1", max_rows=100)
    assert len(short.dr) == 101
    assert all(m.t <= short.dr.t[-1] for m in short.messages)  # type: ignore[union-attr]
    with pytest.raises(LogFormatError, match="unknown Plaza dataset 'plaza3'"):
        load_plaza("plaza3")  # type: ignore[arg-type]
    with pytest.raises(LogFormatError, match="max_rows=0"):
        load_plaza("plaza1", max_rows=0)
    r = raw("Plaza2")
    with pytest.raises(LogFormatError, match="one more row"):
        plaza_from_arrays("plaza2", r["dr"], r["td"], r["GT"][1:], r["DRp"][1:], r["TL"])

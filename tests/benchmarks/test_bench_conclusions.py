"""benchmarks.conclusions, benchmarks.thesis_study and ``coopnav bench``."""

from __future__ import annotations

import copy
import dataclasses
import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest

from benchmarks import thesis_study
from benchmarks.conclusions import Verdict, judge, spearman
from coopnav.cli.main import EXIT_ERROR, main
from sim.study import sweeps as sweeps_module

BASELINE_M = 200.0
Point = dict[str, float]
#: The few swept values the thesis-study tests run (every fifth of each sweep's).
TINY_VALUES = {name: sweep.values[::5] for name, sweep in sweeps_module.SWEEPS.items()}


def points(xs: Sequence[float], residual: Sequence[float], pre: Sequence[float] | None = None) -> list[Point]:
    """Minimal sweep summaries."""
    pre_error = pre if pre is not None else [100.0] * len(xs)
    return [
        {"x": float(x), "residual_mean_m": float(r), "pre_error_mean_m": float(p)}
        for x, r, p in zip(xs, residual, pre_error, strict=True)
    ]


def good_sweeps() -> dict[str, list[Point]]:
    """Summaries in which every one of the thesis's trends holds."""
    return {
        "transit-time": points([0, 100, 200, 300], [5, 10, 20, 40]),
        "baseline-length": points([50, 100, 200, 400], [3, 4, 6, 9]),
        "range-errors": points([0, 2, 4, 6], [10, 11, 12, 14]),
        "baseline-distance": points(
            [0, 100, 200, 400, 800, 1200], [10, 3, 2, 3, 5, 8], pre=[300, 250, 200, 150, 100, 50]
        ),
    }


GOOD_SINGLE = {"pre_error_m": 294.3, "residual_m": 42.4, "percent_reduction": 85.6}


def by_claim(verdicts: Sequence[Verdict], word: str) -> Verdict:
    """The one verdict whose claim or source mentions ``word``."""
    found = [v for v in verdicts if word in v.claim or word in v.source]
    assert len(found) == 1, [v.claim for v in verdicts]
    return found[0]


# --- spearman ------------------------------------------------------------------------------------


def test_spearman_perfectly_increasing_is_one() -> None:
    assert spearman([1, 2, 3, 4, 5], [10, 20, 25, 100, 1000]) == pytest.approx(1.0)


def test_spearman_perfectly_decreasing_is_minus_one() -> None:
    assert spearman([1, 2, 3, 4, 5], [9, 7, 5, 3, -100]) == pytest.approx(-1.0)


def test_spearman_depends_on_ranks_only() -> None:
    x = [0.0, 1.0, 2.0, 3.0, 4.0]
    y = [1.0, 3.0, 2.0, 5.0, 4.0]
    assert spearman(x, y) == pytest.approx(spearman(x, [v**3 for v in y]))
    # classic formula without ties: 1 - 6 sum d^2 / (n (n^2 - 1)); d = (0,1,-1,1,-1)
    assert spearman(x, y) == pytest.approx(1.0 - 6.0 * 4.0 / (5 * 24))


def test_spearman_is_symmetric_and_in_range() -> None:
    x = [3.0, 1.0, 4.0, 1.5, 5.0, 9.0, 2.0, 6.0]
    y = [2.0, 7.0, 1.0, 8.0, 2.8, 1.8, 2.9, 0.5]
    rho = spearman(x, y)
    assert -1.0 <= rho <= 1.0
    assert spearman(y, x) == pytest.approx(rho)


# --- judge ---------------------------------------------------------------------------------------


def test_judge_when_every_trend_holds() -> None:
    verdicts = judge(good_sweeps(), GOOD_SINGLE, BASELINE_M)
    assert len(verdicts) == 7
    assert [v.shown for v in verdicts] == [True] * 7
    for v in verdicts:
        assert v.source
        assert v.claim
        assert v.measure


def test_judge_transit_time_residual_decreasing_is_not_shown() -> None:
    sweeps = good_sweeps()
    sweeps["transit-time"] = points([0, 100, 200, 300], [40, 20, 10, 5])
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    transit = by_claim(verdicts, "Fig. 47")
    assert transit.shown is False
    assert "-1.000" in transit.measure
    assert sum(not v.shown for v in verdicts) == 1


def test_judge_baseline_length_and_range_errors_trends() -> None:
    sweeps = good_sweeps()
    sweeps["baseline-length"] = points([50, 100, 200, 400], [9, 3, 6, 4])
    sweeps["range-errors"] = points([0, 2, 4, 6], [14, 12, 11, 10])
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    assert by_claim(verdicts, "Fig. 49").shown is False
    assert by_claim(verdicts, "Fig. 52").shown is False
    assert by_claim(verdicts, "Fig. 47").shown is True


def test_judge_single_run_needs_more_than_half_reduction() -> None:
    weak = {"pre_error_m": 100.0, "residual_m": 60.0, "percent_reduction": 40.0}
    verdicts = judge(good_sweeps(), weak, BASELINE_M)
    single = by_claim(verdicts, "single run")
    assert single.shown is False
    assert "40.0 %" in single.measure


def test_judge_near_baseline_degradation() -> None:
    sweeps = good_sweeps()
    sweeps["baseline-distance"] = points(
        [0, 100, 200, 400, 800, 1200], [3, 3, 2, 3, 5, 8], pre=[300, 250, 200, 150, 100, 50]
    )
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    assert by_claim(verdicts, "close to the baseline").shown is False
    assert by_claim(verdicts, "degrade again").shown is True


def test_judge_far_degradation_needs_the_best_before_four_baselines() -> None:
    sweeps = good_sweeps()
    sweeps["baseline-distance"] = points([0, 100, 200, 400, 800, 1200], [10, 8, 6, 5, 4, 3], pre=[6, 5, 4, 3, 2, 1])
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    assert by_claim(verdicts, "degrade again").shown is False
    assert by_claim(verdicts, "close to the baseline").shown is True


def test_judge_far_degradation_without_far_points_is_not_shown() -> None:
    sweeps = good_sweeps()
    sweeps["baseline-distance"] = points([0, 100, 200, 400], [10, 3, 2, 6], pre=[4, 3, 2, 1])
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    far = by_claim(verdicts, "degrade again")
    assert far.shown is False
    assert "nan" in far.measure


def test_judge_pre_error_must_fall_with_distance() -> None:
    sweeps = good_sweeps()
    dist = sweeps["baseline-distance"]
    sweeps["baseline-distance"] = [p | {"pre_error_mean_m": 10.0 * i} for i, p in enumerate(dist)]
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    assert by_claim(verdicts, "without correction").shown is False


def test_judge_a_flat_residual_is_not_a_growing_trend() -> None:
    # "the residual grows with the time between TPs" is not borne out by a residual
    # that does not change; spearman() breaks the ties by order and reports rho = +1.
    sweeps = good_sweeps()
    sweeps["transit-time"] = points([0, 100, 200, 300], [7.5, 7.5, 7.5, 7.5])
    verdicts = judge(sweeps, GOOD_SINGLE, BASELINE_M)
    assert by_claim(verdicts, "Fig. 47").shown is False


# --- thesis_study: measure / write / summary_markdown --------------------------------------------


@pytest.fixture(scope="module")
def small_results() -> Iterator[dict[str, Any]]:
    """``measure()`` over tiny sweeps (a few values, few iterations)."""
    with pytest.MonkeyPatch.context() as mp:
        for name, sweep in list(sweeps_module.SWEEPS.items()):
            defaults = dict(sweep.defaults)
            if "iterations" in defaults:
                defaults["iterations"] = 2
            mp.setitem(
                sweeps_module.SWEEPS, name, dataclasses.replace(sweep, values=TINY_VALUES[name], defaults=defaults)
            )
        yield thesis_study.measure()


def test_measure_covers_every_sweep_and_the_single_run(small_results: dict[str, Any]) -> None:
    assert set(small_results["sweeps"]) == set(sweeps_module.SWEEPS)
    for name, sweep in small_results["sweeps"].items():
        expected_xs = [float(x) for x in TINY_VALUES[name]]
        assert [p["x"] for p in sweep["points"]] == expected_xs
        assert sweep["figure"].startswith("Fig.")
    assert small_results["sweeps"]["range-errors"]["config"]["p_spurious"] == 0.4
    single = small_results["single_run"]["result"]
    assert (single["lv_bias_deg"], single["fv_bias_deg"], single["heading_deg"]) == (-3.0, 3.0, 90.0)
    assert single["pre_error_m"] > single["residual_m"]
    assert len(small_results["conclusions"]) == 7
    assert json.loads(json.dumps(small_results, allow_nan=False))["conclusions"] == small_results["conclusions"]


def test_summary_markdown_lists_every_conclusion_and_sweep(small_results: dict[str, Any]) -> None:
    text = thesis_study.summary_markdown(small_results)
    assert text.startswith("# Thesis correction study, reproduced\n")
    for c in small_results["conclusions"]:
        assert c["claim"] in text
    for name in small_results["sweeps"]:
        assert f"## {name} (" in text
    shown = sum(c["shown"] for c in small_results["conclusions"])
    rows = [line for line in text.splitlines() if line.startswith("| Ch. V")]
    assert len(rows) == 7
    assert sum(line.endswith("| yes |") for line in rows) == shown


def test_summary_markdown_says_no_when_not_shown(small_results: dict[str, Any]) -> None:
    results = copy.deepcopy(small_results)
    for c in results["conclusions"]:
        c["shown"] = False
    text = thesis_study.summary_markdown(results)
    assert "| yes |" not in text
    assert text.count("| NO |") == 7


def expected_files() -> set[str]:
    """The files ``write()`` produces."""
    stems = [f"thesis_study_{name.replace('-', '_')}" for name in sweeps_module.SWEEPS]
    return {
        "thesis_study.json",
        "thesis_study.md",
        "thesis_study_single_run.png",
        *(f"{s}.csv" for s in stems),
        *(f"{s}.png" for s in stems),
    }


def test_write_produces_every_file(small_results: dict[str, Any], tmp_path: Path) -> None:
    (tmp_path / "unrelated.txt").write_text("keep\n")
    files = thesis_study.write(small_results, tmp_path)
    assert {f.name for f in files} == expected_files()
    assert {p.name for p in tmp_path.iterdir()} == expected_files() | {"unrelated.txt"}
    assert json.loads((tmp_path / "thesis_study.json").read_text()) == json.loads(json.dumps(small_results))
    for f in files:
        if f.suffix == ".png":
            assert f.read_bytes().startswith(b"\x89PNG")
    csv_lines = (tmp_path / "thesis_study_transit_time.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(small_results["sweeps"]["transit-time"]["points"])


def test_write_is_all_or_nothing(
    small_results: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "unrelated.txt").write_text("keep\n")

    calls: list[str] = []

    def fails_on_second_figure(fig: object, suffix: str, dpi: int = 120) -> bytes:
        calls.append(suffix)
        if len(calls) > 1:
            raise RuntimeError("figure failed")
        return b"\x89PNG fake"

    monkeypatch.setattr(thesis_study, "figure_bytes", fails_on_second_figure)
    with pytest.raises(RuntimeError, match="figure failed"):
        thesis_study.write(small_results, tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["unrelated.txt"]


# --- coopnav bench -------------------------------------------------------------------------------


def test_bench_unknown_name_is_an_error_naming_it(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code = main(["bench", "nonexistent", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == EXIT_ERROR
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("coopnav bench: error: ")
    assert "'nonexistent'" in lines[0]
    assert "thesis-study" in lines[0]
    assert out == ""
    assert list(tmp_path.iterdir()) == []


def test_bench_unknown_name_among_known_ones_runs_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def must_not_run(base: object = None) -> dict[str, Any]:
        raise AssertionError("measure() ran")

    monkeypatch.setattr(thesis_study, "measure", must_not_run)
    code = main(["bench", "thesis-study", "nope", "--out", str(tmp_path)])
    assert code == EXIT_ERROR
    assert "'nope'" in capsys.readouterr().err


@pytest.mark.parametrize("all_shown", [True, False])
def test_bench_thesis_study_writes_results_and_reports_verdicts(
    all_shown: bool,
    small_results: dict[str, Any],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    results = copy.deepcopy(small_results)
    for i, c in enumerate(results["conclusions"]):
        c["shown"] = all_shown or i != 0

    def fake_measure(base: object = None, parallel: object = None) -> dict[str, Any]:
        return results

    def fake_png(fig: object, suffix: str, dpi: int = 120) -> bytes:
        return b"\x89PNG fake"

    monkeypatch.setattr(thesis_study, "measure", fake_measure)
    monkeypatch.setattr(thesis_study, "figure_bytes", fake_png)
    out_dir = tmp_path / "results"
    code = main(["bench", "thesis-study", "--out", str(out_dir)])
    out, _ = capsys.readouterr()
    assert code == (0 if all_shown else 1)
    n = 7 if all_shown else 6
    assert f"thesis-study: {n}/7 conclusions shown" in out
    assert {p.name for p in out_dir.iterdir()} == expected_files()

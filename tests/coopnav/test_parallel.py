"""coopnav.parallel: every executor gives the serial results in order; the study and the benchmarks use it.

Ray starts once for this module (the only one that uses it): a local Ray with two CPUs, since
``local_mode`` is gone from current Ray (``ray.init(local_mode=True)`` raises).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import parallel_jobs
import pytest
from parallel_jobs import fail_on_two, slow_echo

from benchmarks import cli as bench_cli
from benchmarks import estimators_bench
from benchmarks.options import BenchOptions
from coopnav.cli.main import EXIT_ERROR, EXIT_USAGE, main
from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.parallel import EXECUTORS, SERIAL, Executor, ParallelConfig, map_seeds
from sim.study.config import StudyConfig
from sim.study.sweeps import SWEEPS, run_sweep

RAY_CPUS = 2
#: Shortened simulator runs for the estimator benchmark's seeds (about 0.25 s each).
SHORT_S = 300.0


@pytest.fixture(scope="module")
def ray_started() -> Iterator[None]:
    """A local Ray for the whole module, started by ``map_seeds`` itself the first time."""
    ray = pytest.importorskip("ray")
    # Ray's workers cannot import the test jobs' module (pytest put its directory on the path
    # here only), so those travel by value; library jobs still go by reference.
    ray.cloudpickle.register_pickle_by_value(parallel_jobs)
    assert map_seeds(math.sqrt, [4.0, 9.0], "ray", RAY_CPUS) == [2.0, 3.0]
    yield
    ray.shutdown()


@pytest.fixture(params=EXECUTORS)
def executor(request: pytest.FixtureRequest) -> Executor:
    """Each executor in turn; Ray's runs need the module's Ray."""
    name: Executor = request.param
    if name == "ray":
        request.getfixturevalue("ray_started")
    return name


def without_wall_times(run: tuple[dict[str, dict[str, Any]], list[float]]) -> Any:
    """An estimator seed's result minus what is measured with a clock."""
    scores, crlb = run
    return {name: {k: v for k, v in s.items() if k != "wall_s"} for name, s in scores.items()}, crlb


# --- map_seeds ---------------------------------------------------------------------------------


def test_results_come_back_in_the_items_order(executor: Executor) -> None:
    items = [(i, 0.05 * (5 - i)) for i in range(6)]
    assert map_seeds(slow_echo, items, executor, workers=2) == list(range(6))


def test_progress_counts_every_job(executor: Executor) -> None:
    calls: list[tuple[int, int]] = []
    out = map_seeds(math.factorial, [3, 4, 5], executor, 2, on_result=lambda d, n: calls.append((d, n)))
    assert out == [6, 24, 120]
    assert calls == [(1, 3), (2, 3), (3, 3)]


def test_a_failing_job_raises_its_own_error(executor: Executor) -> None:
    with pytest.raises(ConfigError, match="item 2 is bad"):
        map_seeds(fail_on_two, [1, 2, 3], executor, workers=2)


def test_no_items_give_no_results(executor: Executor) -> None:
    assert map_seeds(math.sqrt, [], executor) == []


def test_config_map_is_map_seeds() -> None:
    assert ParallelConfig("process", 2).map(abs, [-1, 2, -3]) == [1, 2, 3]
    assert SERIAL.map(abs, iter([-4])) == [4]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"executor": "dask"}, "executor='dask'"),
        ({"workers": 0}, "workers=0"),
        ({"executor": "process", "ray_address": "ray://head:10001"}, "Ray address applies to the ray executor"),
    ],
)
def test_bad_configuration_is_one_line(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        ParallelConfig(**kwargs)
    assert "\n" not in str(info.value)


def test_missing_ray_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(ConfigError) as info:
        map_seeds(math.sqrt, [1.0], "ray")
    assert str(info.value) == "the ray executor needs Ray, which is not installed: pip install 'coopnav[ray]'"


# --- the study and the estimator benchmark give the serial numbers on every executor -----------


def test_study_sweep_is_the_same_on_every_executor(executor: Executor) -> None:
    cfg = StudyConfig(p_spurious=0.4, iterations=3, seed=7)
    serial = run_sweep(SWEEPS["range-errors"], cfg, [0.0, 4.0, 20.0, 8.0])
    assert run_sweep(SWEEPS["range-errors"], cfg, [0.0, 4.0, 20.0, 8.0], parallel=ParallelConfig(executor, 2)) == serial
    assert [p["x"] for p in serial] == [0.0, 4.0, 20.0, 8.0]
    assert len({p["residual_mean_m"] for p in serial}) == 4  # the spurious ranges really differ


def test_study_values_do_not_depend_on_their_neighbours_in_parallel() -> None:
    cfg = StudyConfig(p_spurious=0.4, iterations=2)
    alone = run_sweep(SWEEPS["range-errors"], cfg, [10.0])
    among = run_sweep(SWEEPS["range-errors"], cfg, [2.0, 10.0, 6.0], parallel=ParallelConfig("process", 2))
    assert among[1] == alone[0]


def test_a_bad_swept_value_fails_before_any_work(monkeypatch: pytest.MonkeyPatch) -> None:
    def must_not_run(*args: object, **kwargs: object) -> list[object]:
        raise AssertionError("jobs were started")

    monkeypatch.setattr(ParallelConfig, "map", must_not_run)
    with pytest.raises(ConfigError, match="baseline length"):
        run_sweep(SWEEPS["baseline-length"], StudyConfig(), [100.0, 0.0], parallel=ParallelConfig("process"))


@pytest.fixture(scope="module")
def serial_seeds() -> list[Any]:
    """Two short estimator-benchmark seeds (one with spurious ranges), run in this process."""
    return [without_wall_times(estimators_bench.sim_seed(job)) for job in ((False, 0, SHORT_S), (True, 1, SHORT_S))]


def test_estimator_seeds_are_the_same_on_every_executor(executor: Executor, serial_seeds: list[Any]) -> None:
    jobs = [(False, 0, SHORT_S), (True, 1, SHORT_S)]
    runs = map_seeds(estimators_bench.sim_seed, jobs, executor, workers=2)
    assert [without_wall_times(r) for r in runs] == serial_seeds
    assert set(serial_seeds[0][0]) == set(registry.names())


def test_estimator_measure_takes_the_executor(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple[ParallelConfig, object, list[object]]] = []

    def record(self: ParallelConfig, fn: object, items: list[object], on_result: object = None) -> list[object]:
        seen.append((self, fn, list(items)))
        return [None] * len(seen[-1][2])

    monkeypatch.setattr(ParallelConfig, "map", record)
    monkeypatch.setattr(estimators_bench, "study_cases", lambda prior: [])
    monkeypatch.setattr(estimators_bench, "summarise", lambda runs: {"runs": len(runs)})
    out = estimators_bench.measure(seeds=2, parallel=ParallelConfig("serial", 3), duration_s=SHORT_S)
    where, job = ParallelConfig("serial", 3), estimators_bench.sim_seed
    assert seen == [
        (where, job, [(False, 0, SHORT_S), (False, 1, SHORT_S)]),
        (where, job, [(True, 0, SHORT_S), (True, 1, SHORT_S)]),
    ]
    assert out["results"]["sim-correction"] == {"runs": 2}


# --- the command lines -------------------------------------------------------------------------


def study_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    code = main(["study", *argv, "--format", "json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def test_study_cli_prints_the_same_on_every_executor(executor: Executor, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["range-errors", "--values", "0,6,12", "--iterations", "2", "--seed", "3"]
    assert study_json([*argv, "--executor", executor, "--workers", "2"], capsys) == study_json(
        [*argv, "--executor", "serial"], capsys
    )


@pytest.mark.parametrize("command", [["study", "transit-time"], ["bench", "kernels"]])
@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--executor", "dask"], "--executor: invalid choice: 'dask'"),
        (["--workers", "0"], "--workers=0 must be >= 1"),
        (["--workers", "two"], "--workers='two' is not a whole number"),
    ],
)
def test_bad_parallel_flags_are_usage_errors(
    command: list[str], flags: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        main([*command, *flags])
    assert info.value.code == EXIT_USAGE
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    assert message in lines[0]


def test_ray_address_without_ray_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["study", "transit-time", "--values", "0", "--ray-address", "auto"])
    assert code == EXIT_ERROR
    assert capsys.readouterr().err.strip() == (
        "coopnav study: error: --ray-address applies to --executor ray, not to --executor process"
    )


def test_study_cli_without_ray_names_the_extra(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    code = main(["study", "transit-time", "--values", "0,100", "--executor", "ray"])
    assert code == EXIT_ERROR
    err = capsys.readouterr().err.strip()
    assert err == "coopnav study: error: the ray executor needs Ray, which is not installed: pip install 'coopnav[ray]'"


def test_bench_passes_the_options_to_every_runner(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    seen: list[tuple[str, Path, BenchOptions]] = []
    runners: dict[str, bench_cli.Runner] = {}
    for name in ("thesis-study", "kernels"):

        def runner(out_dir: Path, options: BenchOptions, name: str = name) -> int:
            seen.append((name, out_dir, options))
            return 0

        runners[name] = runner
    monkeypatch.setattr(bench_cli, "load_runner", runners.__getitem__)
    code = main(["bench", "thesis-study", "kernels", "--out", str(tmp_path), "--executor", "serial", "--workers", "3"])
    assert code == 0
    expected = BenchOptions(ParallelConfig("serial", 3))
    assert seen == [("thesis-study", tmp_path, expected), ("kernels", tmp_path, expected)]


def test_bench_runs_every_benchmark_when_one_misses_its_goal(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    ran: list[str] = []
    codes = {"sim": 1, "estimators": 0, "ftl": 2}

    def runner_of(name: str) -> bench_cli.Runner:
        def runner(out_dir: Path, options: BenchOptions) -> int:
            ran.append(name)
            return codes[name]

        return runner

    monkeypatch.setattr(bench_cli, "load_runner", runner_of)
    assert main(["bench", "sim", "estimators", "ftl", "--out", str(tmp_path)]) == 1  # the first miss
    assert ran == ["sim", "estimators", "ftl"]


def test_bench_defaults_to_a_local_process_pool(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    seen: list[BenchOptions] = []

    def runner(out_dir: Path, options: BenchOptions) -> int:
        seen.append(options)
        return 0

    monkeypatch.setattr(bench_cli, "load_runner", {"ftl": runner}.__getitem__)
    assert main(["bench", "ftl", "--out", str(tmp_path)]) == 0
    assert seen == [BenchOptions()]
    assert seen[0].parallel == ParallelConfig("process", None, None)

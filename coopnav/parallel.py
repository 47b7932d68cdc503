"""Run independent jobs (Monte Carlo seeds, swept values) serially, in local processes or on Ray.

Every job is a pure function of its item, and the item carries whatever seeds
the job's random numbers, so a job's result does not depend on where it runs,
on which other jobs run beside it or in what order they finish:
:func:`map_seeds` gives the same list, in the items' order, on every executor.

* ``serial``: one after another in this process (debugging, profiling).
* ``process`` (the default): a local :class:`~concurrent.futures.ProcessPoolExecutor`.
  Its workers start from a ``forkserver`` (``spawn`` where there is none), never
  by ``fork``: forking a parent that runs threads (Ray's, gRPC's, a BLAS pool's)
  can deadlock the child. So ``fn`` must be a module-level function and the
  items and results picklable.
* ``ray``: Ray tasks (``pip install 'coopnav[ray]'``) on the cluster at
  ``ray_address`` or ``$RAY_ADDRESS`` if one is given, else on a local Ray
  started with ``workers`` CPUs. Ray stays up for the rest of the process, so
  later calls do not pay its start-up again; a Ray already initialised by the
  caller is used as it is. Arrays in the results come back read-only (Ray
  hands them out of its object store without copying).

The command-line tools share :func:`add_arguments` and :func:`from_args` so
every ``--executor`` / ``--workers`` / ``--ray-address`` means the same.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, get_args

from coopnav import validate
from coopnav.errors import ConfigError

T = TypeVar("T")
R = TypeVar("R")

Executor = Literal["serial", "process", "ray"]
EXECUTORS: tuple[Executor, ...] = get_args(Executor)
DEFAULT_EXECUTOR: Executor = "process"
#: The environment variable Ray itself reads for the cluster to join.
RAY_ADDRESS_ENV = "RAY_ADDRESS"
RAY_INSTALL_HINT = "pip install 'coopnav[ray]'"

#: Called with ``(done, total)`` each time a job finishes (for progress bars).
Progress = Callable[[int, int], None]


@dataclass(frozen=True, slots=True)
class ParallelConfig:
    """Where :func:`map_seeds` runs its jobs.

    Attributes:
        executor: ``"serial"``, ``"process"`` or ``"ray"``.
        workers: Processes for ``process``; CPUs of a local Ray for ``ray``
            (default: the CPUs this process may use). A cluster Ray joined by
            address uses the cluster's CPUs.
        ray_address: The Ray cluster to join (default ``$RAY_ADDRESS``, else a
            local Ray); only with ``executor="ray"``.
    """

    executor: Executor = DEFAULT_EXECUTOR
    workers: int | None = None
    ray_address: str | None = None

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ConfigError(f"executor={self.executor!r}: use one of {list(EXECUTORS)}")
        if self.workers is not None:
            validate.int_at_least("workers", self.workers, 1)
        if self.ray_address is not None and self.executor != "ray":
            raise ConfigError(f"a Ray address applies to the ray executor, not to {self.executor!r}")

    def map(self, fn: Callable[[T], R], items: Iterable[T], on_result: Progress | None = None) -> list[R]:
        """:func:`map_seeds` with this configuration.

        Args:
            fn: The job, a module-level function of one item.
            items: One item per job.
            on_result: Called with ``(done, total)`` as jobs finish.

        Returns:
            ``[fn(item) for item in items]``.
        """
        return map_seeds(fn, items, self.executor, self.workers, ray_address=self.ray_address, on_result=on_result)


#: Run in this process: what library functions default to.
SERIAL = ParallelConfig("serial")


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def map_seeds(
    fn: Callable[[T], R],
    items: Iterable[T],
    executor: Executor = DEFAULT_EXECUTOR,
    workers: int | None = None,
    *,
    ray_address: str | None = None,
    on_result: Progress | None = None,
) -> list[R]:
    """Apply ``fn`` to every item on the chosen executor and return the results in order.

    Args:
        fn: The job: a module-level function of one item whose result depends on
            the item alone (give every item its own seed).
        items: One item per job.
        executor: ``"serial"``, ``"process"`` or ``"ray"`` (see the module docstring).
        workers: Processes, or CPUs of a local Ray (default: the available CPUs).
        ray_address: The Ray cluster to join (default ``$RAY_ADDRESS``, else local).
        on_result: Called with ``(done, total)`` as jobs finish.

    Returns:
        ``[fn(item) for item in items]``.

    Raises:
        ConfigError: For a bad executor or worker count, or ``ray`` without Ray installed.
    """
    config = ParallelConfig(executor, workers, ray_address)  # validates
    todo = list(items)
    n = min(len(todo), config.workers or available_cpus())
    # One job or one worker: a pool would only add its start-up (the results are the same).
    if config.executor == "serial" or (config.executor == "process" and n <= 1):
        return _map_serial(fn, todo, on_result)
    if config.executor == "process":
        return _map_processes(fn, todo, n, on_result)
    return _map_ray(fn, todo, config.workers, config.ray_address, on_result)


def _map_serial(fn: Callable[[T], R], items: Sequence[T], on_result: Progress | None) -> list[R]:
    out = []
    for i, item in enumerate(items):
        out.append(fn(item))
        if on_result is not None:
            on_result(i + 1, len(items))
    return out


def _preload(fn: Callable[..., Any]) -> list[str]:
    """What the fork server imports before it forks any worker.

    ``coopnav``, the job's own module (and so whatever it imports) and the main
    module's package (pytest's, say), which every worker would otherwise import
    again for itself: seconds per worker for GTSAM, filterpy and SciPy. Not
    everything this process has imported: the ``coopnav`` command loads every
    plugin to build its parser, and a study's workers need none of the heavy
    ones.
    """
    names = ["coopnav"]
    module = getattr(fn, "__module__", None)
    if module and module != "__main__":
        names.append(module)
    main_spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if main_spec is not None and main_spec.name:
        names.append(main_spec.name.partition(".")[0])
    return names


def _context(fn: Callable[..., Any]) -> multiprocessing.context.BaseContext:
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    # Only the first pool of a process starts the server, so the first job's module is
    # preloaded; later pools' workers import their own jobs' modules.
    context.set_forkserver_preload(_preload(fn))
    return context


def _map_processes(fn: Callable[[T], R], items: Sequence[T], workers: int, on_result: Progress | None) -> list[R]:
    context = _context(fn)
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures: list[Future[R]] = [pool.submit(fn, item) for item in items]
        try:
            for done, future in enumerate(as_completed(futures), start=1):
                future.result()  # a failed job raises here, before the others are awaited
                if on_result is not None:
                    on_result(done, len(items))
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        return [f.result() for f in futures]


def _import_ray() -> Any:
    try:
        import ray  # noqa: PLC0415 -- optional: only the ray executor needs it
    except ImportError:
        raise ConfigError(f"the ray executor needs Ray, which is not installed: {RAY_INSTALL_HINT}") from None
    return ray


def _call(fn: Callable[[T], R], item: T) -> R:
    """Ray's one task: every job goes through it so ``fn`` may be any picklable callable."""
    return fn(item)


def _map_ray(
    fn: Callable[[T], R], items: Sequence[T], workers: int | None, address: str | None, on_result: Progress | None
) -> list[R]:
    ray = _import_ray()
    if not ray.is_initialized():
        address = address or os.environ.get(RAY_ADDRESS_ENV) or None
        if address is not None:
            ray.init(address=address)
        else:
            ray.init(num_cpus=workers or available_cpus(), include_dashboard=False)
    task = ray.remote(num_cpus=1)(_call)
    fn_ref = ray.put(fn)  # shipped once, not with every item
    refs = [task.remote(fn_ref, item) for item in items]
    slot = {ref: i for i, ref in enumerate(refs)}
    results: list[Any] = [None] * len(refs)
    pending = list(refs)
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            results[slot[ready[0]]] = ray.get(ready[0])  # a failed job raises here, as soon as it fails
            if on_result is not None:
                on_result(len(refs) - len(pending), len(refs))
    except BaseException as exc:
        for ref in pending:
            ray.cancel(ref)
        # Raise what the job raised (a ConfigError stays one), as the other executors do.
        if isinstance(exc, ray.exceptions.RayTaskError) and isinstance(exc.cause, BaseException):
            raise exc.cause from exc
        raise
    return results


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--workers={text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"--workers={value} must be >= 1")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--executor``, ``--workers`` and ``--ray-address`` to a command.

    Args:
        parser: The command's parser.
    """
    group = parser.add_argument_group("parallel runs")
    group.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=DEFAULT_EXECUTOR,
        help=f"where independent runs go: {', '.join(EXECUTORS)} ({DEFAULT_EXECUTOR}; ray needs {RAY_INSTALL_HINT})",
    )
    group.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help="processes, or a local Ray's CPUs (the available CPUs)",
    )
    group.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDRESS",
        help=f"Ray cluster to join with --executor ray (${RAY_ADDRESS_ENV}, else a local Ray)",
    )


def from_args(args: argparse.Namespace) -> ParallelConfig:
    """The configuration the options of :func:`add_arguments` give.

    Args:
        args: Parsed arguments.

    Returns:
        The configuration.

    Raises:
        ConfigError: If ``--ray-address`` is given without ``--executor ray``.
    """
    if args.ray_address is not None and args.executor != "ray":
        raise ConfigError(f"--ray-address applies to --executor ray, not to --executor {args.executor}")
    return ParallelConfig(args.executor, args.workers, args.ray_address)

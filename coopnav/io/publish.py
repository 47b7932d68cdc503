"""Output directories that appear whole or not at all, one run at a time.

A run first *claims* its destination ``PARENT/NAME`` (:func:`claim_output`):
it takes a lock on ``PARENT/.NAME.lock`` for the whole run, so a second run
into the same destination fails at once instead of racing the first. Holding
the lock proves that any staging left for that name is stale (its run was
killed), so it is removed, and an overwrite cut short is rolled back. The
outputs are written into one hidden sibling, ``PARENT/.NAME.staging-XXXX``,
and published with a single ``rename`` onto the destination: readers see the
complete new directory or none at all, never some of its files.

An existing non-empty destination is refused unless the caller overwrites; an
empty directory counts as absent. Overwriting renames the old directory aside
(``PARENT/.NAME.old-XXXX``), renames the new one in, then deletes the old:
between the two renames (two system calls) the destination is briefly absent,
and a run killed there leaves the old directory aside, which the next run
restores. The results of two runs are never mixed.

Shared folders that collect files of several producers (the benchmarks'
``benchmarks/results/``) use :func:`staged_files` instead: the same claim and
staging, then a move of each file into the existing folder.

Locking uses ``fcntl.flock`` (:mod:`coopnav.io.lockfile`) and so is POSIX-only;
elsewhere runs are not serialised (everything else works the same). What makes a
destination unwritable is :mod:`coopnav.io.output_checks`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from coopnav.errors import OutputError
from coopnav.io.atomic import (
    NAME_MAX,
    current_umask,
    missing_parents,
    output_error,
    path_problem,
    remove_empty,
)
from coopnav.io.lockfile import lock, release
from coopnav.io.output_checks import check_destination, is_absent, named

#: The characters :func:`tempfile.mkdtemp` draws its random part from.
_RANDOM_PART = r"[a-z0-9_]+"
_STAGING, _OLD = "staging", "old"
#: Room the sibling names add to the destination's: "." + ".staging-" + mkdtemp's 8 random characters, rounded up.
_SIBLING_EXTRA = 32


@dataclass
class OutputClaim:
    """A destination directory locked for one run; :meth:`staging` writes and publishes it.

    Attributes:
        dest: The destination directory.
        overwrite: Replace an existing non-empty destination.
        shared: A folder that collects several producers' files (see
            :func:`staged_files`): its contents are expected, and its lock,
            held only while moving files in, is waited for.
        published: Whether the outputs have been published.
    """

    dest: Path
    overwrite: bool = False
    shared: bool = False
    published: bool = False
    _created: list[Path] = field(default_factory=list)

    @property
    def _prefix(self) -> str:
        """What this destination's siblings start with: ``.NAME.``, or a digest of a name too long for that."""
        name = self.dest.name
        if len(os.fsencode(name)) > NAME_MAX - _SIBLING_EXTRA:
            name = hashlib.sha256(os.fsencode(name)).hexdigest()[:_SIBLING_EXTRA]
        return f".{name}."

    @property
    def lock_path(self) -> Path:
        """The lock file beside the destination."""
        return self.dest.parent / f"{self._prefix}lock"

    def _siblings(self, kind: str) -> list[Path]:
        """This destination's staging (or set-aside) directories in its parent."""
        pattern = re.compile(re.escape(f"{self._prefix}{kind}-") + _RANDOM_PART)
        return sorted(p for p in self.dest.parent.iterdir() if pattern.fullmatch(p.name))

    def _recover(self) -> None:
        """Remove what killed runs left: their staging, and an overwrite's old copy once replaced."""
        for stale in self._siblings(_STAGING):
            shutil.rmtree(stale)
        old = self._siblings(_OLD)
        if old and self._absent():  # killed between its two renames: the old one is still whole
            os.rename(old.pop(), self.dest)
        for stale in old:
            shutil.rmtree(stale)

    def _check(self, inputs: Sequence[Path]) -> None:
        check_destination(self.dest, inputs, overwrite=self.overwrite, shared=self.shared)

    @contextlib.contextmanager
    def _stage(self) -> Iterator[Path]:
        """A fresh staging directory beside the destination, removed when the block ends."""
        try:
            stage = Path(tempfile.mkdtemp(prefix=f"{self._prefix}{_STAGING}-", dir=self.dest.parent))
            os.chmod(stage, 0o777 & ~current_umask())  # what mkdir gives, not mkdtemp's private 0700
        except OSError as exc:
            raise output_error(self.dest, exc) from exc
        try:
            yield stage
        except OSError as exc:  # writing an output: one line, never a traceback
            raise output_error(self.dest, exc) from exc
        except OutputError as exc:  # a writer's error names its file where it will be published, not the stage
            if str(stage) not in str(exc):
                raise
            raise type(exc)(str(exc).replace(str(stage), str(self.dest))) from exc
        finally:
            shutil.rmtree(stage, ignore_errors=True)

    @contextlib.contextmanager
    def staging(self) -> Iterator[Path]:
        """Stage the outputs and publish them with one rename if the block succeeds.

        Yields:
            The staging directory to write every output into.

        Raises:
            OutputError: If an output cannot be written or published; nothing is published then.
        """
        with self._stage() as stage:
            yield stage
            self._publish(stage)

    def _absent(self) -> bool:
        """Whether the destination is missing or an empty directory (which a rename replaces)."""
        return is_absent(self.dest)

    def _publish(self, stage: Path) -> None:
        if self._absent():
            os.rename(stage, self.dest)  # a POSIX rename replaces an empty directory
        else:
            aside = Path(tempfile.mkdtemp(prefix=f"{self._prefix}{_OLD}-", dir=self.dest.parent))
            try:
                os.rename(self.dest, aside)
            except BaseException:
                aside.rmdir()
                raise
            try:
                os.rename(stage, self.dest)
            except BaseException:
                os.rename(aside, self.dest)
                raise
            shutil.rmtree(aside, ignore_errors=True)
        self.published = True


@contextlib.contextmanager
def claim_output(dest: str | Path, *, overwrite: bool = False, inputs: Sequence[Path] = ()) -> Iterator[OutputClaim]:
    """Lock ``dest`` for the block and check that it may be written.

    Args:
        dest: The output directory.
        overwrite: Replace an existing non-empty ``dest`` (whole, on publishing).
        inputs: Files and directories the run reads: ``dest`` may neither lie
            inside one nor hold one.

    Yields:
        The claim; write with :meth:`OutputClaim.staging`.

    Raises:
        OutputError: If another run holds ``dest``, ``dest`` is a file, not
            empty (without ``overwrite``), overlaps an input, or cannot be written.
    """
    with _claim(OutputClaim(named(Path(dest)), overwrite), inputs) as claim:
        yield claim


@contextlib.contextmanager
def _claim(claim: OutputClaim, inputs: Sequence[Path]) -> Iterator[OutputClaim]:
    problem = path_problem(claim.dest)
    if problem is not None:
        raise OutputError(f"--out {claim.dest}: {problem}")
    fd: int | None = None
    try:
        try:
            claim._created = missing_parents(claim.dest)
            claim.dest.parent.mkdir(parents=True, exist_ok=True)
            fd = lock(claim.lock_path, wait=claim.shared)
            if fd is None:
                raise OutputError(
                    f"--out {claim.dest} is being written by another run (it holds {claim.lock_path}); "
                    "wait for it to finish or choose another directory"
                )
            claim._recover()
            claim._check(inputs)
        except OSError as exc:
            raise output_error(claim.dest, exc) from exc
        yield claim
    finally:
        if fd is not None:
            release(claim.lock_path, fd)
        if not claim.published:  # leave no directory this run created and did not fill
            remove_empty(claim._created)


@contextlib.contextmanager
def staged_files(dest: str | Path) -> Iterator[Path]:
    """Stage files for the shared folder ``dest`` and move them in only if the block succeeds.

    Files already in ``dest`` that the block does not produce are left alone.
    The files are staged in one sibling directory of ``dest`` (as for
    :func:`claim_output`, with its lock) and moved in one by one, each with an
    atomic replace: a crash during the moves can leave some new files beside
    older ones, acceptable for a folder that collects the results of separate
    producers, and never a half-written file.

    Args:
        dest: The destination directory (created if missing).

    Yields:
        A temporary directory to write into.

    Raises:
        OutputError: If the files cannot be written or moved.
    """
    with _claim(OutputClaim(named(Path(dest)), shared=True), ()) as claim, claim._stage() as stage:
        yield stage
        claim.dest.mkdir(exist_ok=True)
        for item in sorted(stage.rglob("*")):
            if item.is_file():
                final = claim.dest / item.relative_to(stage)
                final.parent.mkdir(parents=True, exist_ok=True)
                os.replace(item, final)
        claim.published = True

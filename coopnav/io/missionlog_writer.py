"""Writing a mission log (:mod:`coopnav.io.missionlog` defines the format and reads it)."""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from coopnav.io.atomic import atomic_writer, output_error
from coopnav.io.bags.beacons import Beacon, beacons_mapping
from coopnav.io.missionlog import BEACONS_KEY, FORMAT, VERSION, record_to_json
from coopnav.messages import Message


class MissionLogWriter:
    """Stream records into a mission log that appears only when complete.

    Use as a context manager. Records go to a temporary body file as they come;
    ``metadata`` may be added to until the end (a simulator knows each vehicle's
    DR error rate only then). On a clean exit the header and the body are joined
    into a temporary file beside the destination, which is renamed into place
    (streamed, so a log of any length is never held in memory); if the block
    raises, nothing is left behind.

    Attributes:
        path: The destination.
        metadata: The header's metadata (JSON-serialisable), still editable.
        beacons: The fixed beacons the header carries.
        count: Records written so far.
    """

    def __init__(self, path: str | Path, metadata: Mapping[str, Any], beacons: Iterable[Beacon] = ()) -> None:
        """Open the temporary body file beside ``path``.

        Args:
            path: The destination ``.jsonl`` file.
            metadata: Initial metadata for the header.
            beacons: Fixed beacons (a log's, :attr:`coopnav.io.log.MissionLog.beacons`), written
                in the header so that reading the log back gives them.

        Raises:
            OutputError: If the destination directory cannot be written.
        """
        self.path = Path(path)
        self.metadata: dict[str, Any] = dict(metadata)
        self.beacons = tuple(beacons)
        self.count = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # Closed in __exit__: the writer is itself the context manager.
            self._body: IO[bytes] = tempfile.TemporaryFile("w+b", dir=self.path.parent)  # noqa: SIM115
        except OSError as exc:
            raise output_error(self.path, exc) from exc

    def write(self, record: Message) -> None:
        """Append one record.

        Args:
            record: The record.
        """
        self._body.write((record_to_json(record) + "\n").encode("utf-8"))
        self.count += 1

    def __enter__(self) -> MissionLogWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if exc_type is None:
                header: dict[str, Any] = {"format": FORMAT, "version": VERSION, "metadata": self.metadata}
                if self.beacons:  # unwritten without any, as before beacons were carried
                    header[BEACONS_KEY] = beacons_mapping(self.beacons)
                self._body.seek(0)
                with atomic_writer(self.path) as out:
                    out.write((json.dumps(header, separators=(",", ":"), allow_nan=False) + "\n").encode("utf-8"))
                    shutil.copyfileobj(self._body, out)
        finally:
            self._body.close()

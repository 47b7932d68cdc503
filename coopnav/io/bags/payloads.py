"""Serialised messages as one byte buffer and each message's place in it, not one ``bytes`` object each.

A 15-minute log at 65 Hz is 234 000 messages; cutting each into its own
``bytes`` and joining them again for numpy cost more than decoding them. So
the raw messages of a read are kept as :class:`Payloads`: the buffer (a ROS1
bag's decompressed chunks, end to end) and each message's start and length.
A topic's messages are a selection of the same buffer (:meth:`Payloads.take`,
no copy); some bytes of every message are one numpy gather
(:meth:`Payloads.block`); one message is ``bytes`` only when asked for
(``payloads[i]``, what rosbags deserialises).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


@dataclass(frozen=True, slots=True)
class Payloads(Sequence[bytes]):
    """Some serialised messages, in one buffer.

    Attributes:
        buffer: The bytes they lie in (``uint8``).
        start: Each message's first byte in ``buffer``.
        size: Each message's length.
    """

    buffer: np.ndarray
    start: np.ndarray
    size: np.ndarray

    @classmethod
    def of(cls, raws: Sequence[bytes]) -> Payloads:
        """Messages given one by one (a rosbags read), joined into one buffer."""
        size = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
        start = np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.int64) if len(raws) else size
        return cls(np.frombuffer(b"".join(raws), dtype=np.uint8), start, size)

    def __len__(self) -> int:
        return len(self.start)

    @overload
    def __getitem__(self, i: int) -> bytes: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[bytes]: ...
    def __getitem__(self, i: int | slice) -> bytes | Sequence[bytes]:
        if isinstance(i, slice):
            return self.take(np.arange(len(self))[i])
        a = int(self.start[i])
        return self.buffer[a : a + int(self.size[i])].tobytes()

    def __iter__(self) -> Iterator[bytes]:
        view = self.buffer.data  # a memoryview: each message's bytes copied alone
        for a, n in zip(self.start.tolist(), self.size.tolist(), strict=True):
            yield bytes(view[a : a + n])

    def take(self, index: np.ndarray) -> Payloads:
        """The messages at some positions (the same buffer, not copied)."""
        return Payloads(self.buffer, self.start[index], self.size[index])

    def block(self, offset: int, length: int) -> np.ndarray:
        """``(n, length)`` the bytes from ``offset`` to ``offset + length`` of every message."""
        if not len(self) or not 0 < length <= len(self.buffer):
            return self.buffer[self.start[:, None] + (offset + np.arange(length))]
        # Every window of ``length`` bytes, as a view (no copy): picking rows of it copies n rows,
        # where an (n, length) index array would build and read n * length indices.
        rows: np.ndarray = sliding_window_view(self.buffer, length)[self.start + offset]
        return rows

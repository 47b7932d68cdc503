"""Messages as places in one buffer (coopnav.io.bags.payloads): the same bytes as the messages one by one."""

from __future__ import annotations

import numpy as np

from coopnav.io.bags.payloads import Payloads

SEED = 15


def _messages() -> list[bytes]:
    rng = np.random.default_rng(SEED)
    return [rng.integers(0, 256, size=int(n), dtype=np.uint8).tobytes() for n in rng.integers(8, 40, size=50)]


def test_each_message_and_a_selection_are_the_bytes_given() -> None:
    raws = _messages()
    payloads = Payloads.of(raws)
    assert len(payloads) == len(raws)
    assert [payloads[i] for i in range(len(raws))] == raws
    assert list(payloads) == raws
    pick = np.array([7, 3, 3, 41])
    assert list(payloads.take(pick)) == [raws[i] for i in pick.tolist()]
    assert list(payloads[10:13]) == raws[10:13]


def test_a_block_is_those_bytes_of_every_message() -> None:
    raws = _messages()
    payloads = Payloads.of(raws)
    for offset, length in ((0, 8), (3, 5), (7, 1)):
        expect = np.array([list(r[offset : offset + length]) for r in raws], dtype=np.uint8)
        assert np.array_equal(payloads.block(offset, length), expect)
    assert payloads.block(2, 0).shape == (len(raws), 0)
    assert Payloads.of([]).block(0, 4).shape == (0, 4)

"""The consensus's row hashes: MurmurHash3_x64_128 of each (y, z) row, equal for equal rows.

`edcbba.core.row_hash` is checked against this file's own MurmurHash3, written from the
published algorithm over bytes; both against answers of the reference C implementation
(the `mmh3` package, ``mmh3.hash128(data, 0, True, signed=False)``: low word first).
"""

from __future__ import annotations

import struct

import numpy as np
import pytest

from edcbba.core.row_hash import row_hashes
from edcbba.messages import row_digests

MASK = (1 << 64) - 1


def _rotl(x: int, r: int) -> int:
    return ((x << r) | (x >> (64 - r))) & MASK


def _fmix(k: int) -> int:
    k ^= k >> 33
    k = (k * 0xFF51AFD7ED558CCD) & MASK
    k ^= k >> 33
    k = (k * 0xC4CEB9FE1A85EC53) & MASK
    return k ^ (k >> 33)


def murmur3_x64_128(data: bytes, seed: int = 0) -> tuple[int, int]:
    """MurmurHash3_x64_128 of ``data`` (whole 16-byte blocks only): (h1, h2)."""
    assert len(data) % 16 == 0
    c1, c2 = 0x87C37B91114253D5, 0x4CF5AD432745937F
    h1 = h2 = seed
    for k1, k2 in struct.iter_unpack("<QQ", data):
        k1 = (_rotl((k1 * c1) & MASK, 31) * c2) & MASK
        h1 ^= k1
        h1 = ((_rotl(h1, 27) + h2) * 5 + 0x52DCE729) & MASK
        k2 = (_rotl((k2 * c2) & MASK, 33) * c1) & MASK
        h2 ^= k2
        h2 = ((_rotl(h2, 31) + h1) * 5 + 0x38495AB5) & MASK
    h1 ^= len(data)
    h2 ^= len(data)
    h1 = (h1 + h2) & MASK
    h2 = (h2 + h1) & MASK
    h1, h2 = _fmix(h1), _fmix(h2)
    h1 = (h1 + h2) & MASK
    return h1, (h2 + h1) & MASK


def _row_bytes(bids: np.ndarray, winners: np.ndarray) -> bytes:
    """A row's bytes as the hash reads them: per task its bid, then its winner."""
    return b"".join(struct.pack("<dq", y, z) for y, z in zip(bids.tolist(), winners.tolist()))


def test_both_give_the_reference_implementations_answers():
    assert murmur3_x64_128(b"") == (0, 0)
    assert murmur3_x64_128(bytes(range(32))) == (14298242870731034639, 2019031476393414993)
    bids = np.array([[1.5, 0.0, -0.0]])
    winners = np.array([[3, -1, 7]])
    want = (2265318508650373972, 11156981057976879563)
    assert murmur3_x64_128(_row_bytes(bids[0], winners[0])) == want
    assert tuple(row_hashes(bids, winners, [0])[0].tolist()) == want
    assert row_hashes(np.zeros((1, 0)), np.zeros((1, 0), dtype=np.int64), [0]).tolist() == [[0, 0]]


@pytest.mark.parametrize("n_tasks", [1, 2, 7, 400])
def test_each_row_hashes_as_murmur3_of_its_bytes(n_tasks):
    rng = np.random.default_rng(n_tasks)
    bids = rng.uniform(0, 100, (5, n_tasks))
    bids[0, 0] = -0.0
    winners = rng.integers(-1, 300, (5, n_tasks))
    rows = np.array([4, 0, 2, 2])
    got = row_hashes(bids, winners, rows)
    for n, row in enumerate(rows.tolist()):
        assert tuple(got[n].tolist()) == murmur3_x64_128(_row_bytes(bids[row], winners[row]))
    np.testing.assert_array_equal(row_digests(bids, winners, rows), got)


def test_equal_rows_hash_equal_and_any_changed_entry_changes_the_hash():
    rng = np.random.default_rng(7)
    bids = rng.choice([0.0, 10.0, 40.0], (1, 50))
    winners = rng.integers(-1, 9, (1, 50))
    base = row_hashes(bids, winners, [0])
    assert (row_hashes(bids.copy(), winners.copy(), [0]) == base).all()
    seen = {tuple(base[0].tolist())}
    for j in range(50):
        for change in ("bid", "winner", "sign"):
            y, z = bids.copy(), winners.copy()
            if change == "bid":
                y[0, j] = np.nextafter(y[0, j], np.inf)
            elif change == "winner":
                z[0, j] += 1
            else:  # 0.0 becomes -0.0: equal as numbers, not as bits
                y[0, j] = -y[0, j]
            seen.add(tuple(row_hashes(y, z, [0])[0].tolist()))
    assert len(seen) == 1 + 50 * 3

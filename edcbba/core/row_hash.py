"""128-bit hashes of (y, z) rows, for the sync consensus to recognise equal views in O(1).

MurmurHash3's x64 128-bit function (Appleby, public domain) over each row's bytes taken
task by task: the task's bid (float64) and then its winner (int64), both little-endian,
so one 16-byte block a task; seed 0. It is not a cryptographic hash: the rows are not
chosen to collide, and two different rows share a hash with probability about 2^-128.
Compiled by numba on first use, cached next to this file: a row of 400 tasks hashes in
about a microsecond, where hashlib's blake2b took ten with its per-row Python calls.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["row_hashes"]

_C1 = np.uint64(0x87C37B91114253D5)
_C2 = np.uint64(0x4CF5AD432745937F)


@numba.njit(cache=True, nogil=True)
def _rotl(x, r):
    return (x << np.uint64(r)) | (x >> np.uint64(64 - r))


@numba.njit(cache=True, nogil=True)
def _fmix(k):
    k ^= k >> np.uint64(33)
    k *= np.uint64(0xFF51AFD7ED558CCD)
    k ^= k >> np.uint64(33)
    k *= np.uint64(0xC4CEB9FE1A85EC53)
    k ^= k >> np.uint64(33)
    return k


@numba.njit(cache=True, nogil=True)
def _hash_rows(bids_bits, winners_bits, rows, out):
    five = np.uint64(5)
    for n in range(rows.shape[0]):
        row = rows[n]
        h1 = np.uint64(0)
        h2 = np.uint64(0)
        for j in range(bids_bits.shape[1]):
            k1 = bids_bits[row, j] * _C1
            k1 = _rotl(k1, 31) * _C2
            h1 ^= k1
            h1 = (_rotl(h1, 27) + h2) * five + np.uint64(0x52DCE729)
            k2 = winners_bits[row, j] * _C2
            k2 = _rotl(k2, 33) * _C1
            h2 ^= k2
            h2 = (_rotl(h2, 31) + h1) * five + np.uint64(0x38495AB5)
        length = np.uint64(16 * bids_bits.shape[1])
        h1 ^= length
        h2 ^= length
        h1 += h2
        h2 += h1
        h1 = _fmix(h1)
        h2 = _fmix(h2)
        h1 += h2
        h2 += h1
        out[n, 0] = h1
        out[n, 1] = h2


def row_hashes(bids: np.ndarray, winners: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The hashes of rows ``rows`` of (N, N_t) float64 bids and int64 winners: (len, 2) uint64.

    Equal rows (bit for bit: 0.0 and -0.0 differ) hash equal. The two words are the
    128-bit digest's low and high halves, as MurmurHash3_x64_128 writes them.
    """
    bids_bits = np.ascontiguousarray(bids, dtype="<f8").view(np.uint64)
    winners_bits = np.ascontiguousarray(winners, dtype="<i8").view(np.uint64)
    out = np.empty((len(rows), 2), dtype=np.uint64)
    _hash_rows(bids_bits, winners_bits, np.asarray(rows, dtype=np.int64), out)
    return out

"""Error-rate models: (SINR, bits, modulation and coding) -> chunk success probability.

A frame is evaluated over the chunks in which its interference is constant
(`netsim.reception_chunks`); each chunk of ``nbits`` bits at linear SINR ``snr``
succeeds with probability ``chunk_success(mode, snr, nbits)``, and the frame with the
product over its chunks, as ns-3's InterferenceHelper computes it.

Modes (`MODES`): the eight 802.11a/g OFDM rates (``ofdm-6mbps`` ... ``ofdm-54mbps``,
20 MHz), IEEE 802.15.4 O-QPSK at 2.4 GHz (``oqpsk-250kbps``) and LoRa at 125 kHz
(``lora-sf7`` ... ``lora-sf12``, coding rate 4/5).

Models (`ERROR_MODELS`), each for the modes its source covers:

- ``nist`` (OFDM): uncoded BER of BPSK, QPSK and square M-QAM, then a Chernoff
  union bound over the distance spectrum of the K = 7 convolutional code and its
  punctured rates 2/3 and 3/4 (Pursley and Taipale 1987; Frenger, Orten and Svensson
  1999; ns-3's NistErrorRateModel).
- ``yans`` (OFDM): BER from Eb/N0 with the two leading terms of the union bound,
  hard-decision pairwise error probabilities (Lacage and Henderson, WNS2 2006; ns-3's
  YansErrorRateModel, including its sums that stop at d - 1).
- ``table`` (OFDM): ns-3's default, the AWGN PER tables of `netsim.awgn_tables` at
  reference sizes 32 and 1458 bytes, linear in dB between points, scaled to the
  chunk's size by ``1 - (1 - PER)^(size / ref)`` (IEEE 802.11-14/0803r1); 9 Mbps has
  no table and falls back to ``yans``, as in ns-3.
- ``oqpsk`` (802.15.4): the O-QPSK BER of IEEE 802.15.4-2006 Annex E with 16-ary
  orthogonal spreading, ``BER = 8/15 * 1/16 * sum_{k=2}^{16} (-1)^k C(16, k)
  exp(20 SINR (1/k - 1))`` (ns-3's LrWpanErrorModel).
- ``lora`` (LoRa): the curve fit ``log10 BER = a exp(b SNR_dB)`` of Van den Abeele et
  al., "Scalability analysis of large-scale LoRaWAN networks in ns-3", IEEE IoT
  Journal 4(6), 2017 (Eq. 4), coding rate 4/5, SNR clamped to the fit's range.

In each, a chunk succeeds with ``(1 - BER)^nbits`` (``1 - PER`` for ``table``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from netsim.awgn_tables import AWGN_PER

__all__ = [
    "ERROR_MODELS",
    "MODES",
    "Mode",
    "certain_above",
    "chunk_success",
    "chunk_success_one",
    "models_for",
    "packed_tables",
    "table_success",
]


@dataclass(frozen=True)
class Mode:
    """One modulation and coding scheme.

    Attributes:
        name: The key a scenario gives (``phy.mode``).
        family: ``"ofdm"``, ``"oqpsk"`` or ``"lora"``.
        rate_bps: Bits per second that count towards a chunk's ``nbits``: the data rate
            (OFDM), 250 kb/s (O-QPSK) or the raw rate ``SF * BW / 2^SF`` (LoRa).
        points: Constellation size M (OFDM).
        code: Code rate as (numerator, denominator) (OFDM).
        coded_rate_bps: Coded PHY rate, data rate / code rate (OFDM; YANS's Eb/N0).
        table: This mode's AWGN table name, or None (no table: ``yans`` instead).
        sf: Spreading factor (LoRa).
    """

    name: str
    family: str
    rate_bps: float
    points: int = 0
    code: tuple[int, int] = (1, 1)
    coded_rate_bps: float = 0.0
    table: str | None = None
    sf: int = 0


def _ofdm(mbps: int, points: int, code: tuple[int, int], table: bool = True) -> Mode:
    name = f"ofdm-{mbps}mbps"
    coded = mbps * 1e6 * code[1] / code[0]
    return Mode(name, "ofdm", mbps * 1e6, points, code, coded, name if table else None)


def _lora(sf: int) -> Mode:
    return Mode(f"lora-sf{sf}", "lora", sf * 125e3 / 2**sf, sf=sf)


MODES: dict[str, Mode] = {
    mode.name: mode
    for mode in (
        _ofdm(6, 2, (1, 2)),
        _ofdm(9, 2, (3, 4), table=False),
        _ofdm(12, 4, (1, 2)),
        _ofdm(18, 4, (3, 4)),
        _ofdm(24, 16, (1, 2)),
        _ofdm(36, 16, (3, 4)),
        _ofdm(48, 64, (2, 3)),
        _ofdm(54, 64, (3, 4)),
        Mode("oqpsk-250kbps", "oqpsk", 250e3),
        *(_lora(sf) for sf in range(7, 13)),
    )
}
"""Modes by name."""

ERROR_MODELS: dict[str, tuple[str, ...]] = {
    "threshold": ("ofdm", "oqpsk", "lora"),
    "nist": ("ofdm",),
    "yans": ("ofdm",),
    "table": ("ofdm",),
    "oqpsk": ("oqpsk",),
    "lora": ("lora",),
}
"""Error-rate model name -> the mode families it covers (``threshold``: any)."""


def models_for(family: str) -> tuple[str, ...]:
    """The error-rate models that cover a mode family."""
    return tuple(name for name, families in ERROR_MODELS.items() if family in families)


# The complementary error function over arrays, without scipy (an optional extra).
erfc = np.vectorize(math.erfc, otypes=[float])


# NIST -----------------------------------------------------------------------------

#: Code rate -> (b, distances d, spectrum coefficients c): Pe = 1/(2b) sum c D^d.
_NIST_SPECTRA: dict[tuple[int, int], tuple[int, tuple[int, ...], tuple[float, ...]]] = {
    (1, 2): (1, tuple(range(10, 27, 2)),
             (36, 211, 1404, 11633, 77433, 502690, 3322763, 21292910, 134365911)),
    (2, 3): (2, tuple(range(6, 16)),
             (3, 70, 285, 1276, 6160, 27128, 117019, 498860, 2103891, 8784123)),
    (3, 4): (3, tuple(range(5, 15)),
             (42, 201, 1492, 10469, 62935, 379644, 2253373, 13073811, 75152755, 428005675)),
}  # fmt: skip


def _nist_uncoded(points: int, snr: np.ndarray) -> np.ndarray:
    if points == 2:
        return 0.5 * erfc(np.sqrt(snr))
    if points == 4:
        return 0.5 * erfc(np.sqrt(snr / 2.0))
    side = math.isqrt(points)
    scale = (side - 1) / (side * math.log2(side))
    return scale * erfc(np.sqrt(snr / (2.0 * (points - 1) / 3.0)))


def _nist(mode: Mode, snr: np.ndarray, nbits: np.ndarray) -> np.ndarray:
    p = _nist_uncoded(mode.points, snr)
    b, distances, coefficients = _NIST_SPECTRA[mode.code]
    d = np.sqrt(4.0 * p * (1.0 - p))
    pe = sum(c * d**k for k, c in zip(distances, coefficients, strict=True)) / (2.0 * b)
    return np.where(p == 0.0, 1.0, (1.0 - np.minimum(pe, 1.0)) ** nbits)


# YANS -----------------------------------------------------------------------------

#: (points, code) -> (d_free, a_dfree, a_dfree+1 or None for a single term).
_YANS_TERMS: dict[tuple[int, tuple[int, int]], tuple[int, int, int | None]] = {
    (2, (1, 2)): (10, 11, None),
    (2, (3, 4)): (5, 8, None),
    (4, (1, 2)): (10, 11, 0),
    (16, (1, 2)): (10, 11, 0),
    (4, (3, 4)): (5, 8, 31),
    (16, (3, 4)): (5, 8, 31),
    (64, (2, 3)): (6, 1, 16),
    (64, (3, 4)): (5, 8, 31),
}


def _yans_uncoded(mode: Mode, snr: np.ndarray) -> np.ndarray:
    ebno = snr * 20e6 / math.floor(mode.coded_rate_bps)
    if mode.points == 2:
        return 0.5 * erfc(np.sqrt(ebno))
    m = mode.points
    z = np.sqrt(1.5 * math.log2(m) * ebno / (m - 1.0))
    z1 = (1.0 - 1.0 / math.sqrt(m)) * erfc(z)
    return (1.0 - (1.0 - z1) ** 2) / math.log2(m)


def _pairwise(d: int, p: np.ndarray) -> np.ndarray:
    # Hard-decision pairwise error probability; the i = d term is left out, as ns-3 does.
    q = 1.0 - p
    if d % 2:
        return sum(math.comb(d, i) * p**i * q ** (d - i) for i in range((d + 1) // 2, d))
    half = d // 2
    tail = sum(math.comb(d, i) * p**i * q ** (d - i) for i in range(half + 1, d))
    return tail + 0.5 * math.comb(d, half) * p**half * q**half


def _yans(mode: Mode, snr: np.ndarray, nbits: np.ndarray) -> np.ndarray:
    p = _yans_uncoded(mode, snr)
    dfree, a0, a1 = _YANS_TERMS[mode.points, mode.code]
    pu = a0 * _pairwise(dfree, p)
    if a1 is not None:
        pu = pu + a1 * _pairwise(dfree + 1, p)
    return np.where(p == 0.0, 1.0, (1.0 - np.minimum(pu, 1.0)) ** nbits)


# Table ----------------------------------------------------------------------------

_TABLES = {
    key: (np.array([s for s, _ in points]), np.array([e for _, e in points]))
    for key, points in AWGN_PER.items()
}
_SIZE_THRESHOLD_BYTES = 400


def _table(mode: Mode, snr: np.ndarray, nbits: np.ndarray) -> np.ndarray:
    if mode.table is None:
        return _yans(mode, snr, nbits)
    size = np.maximum(1, np.floor_divide(nbits, 8)).astype(float)
    with np.errstate(divide="ignore"):
        snr_db = np.floor(100.0 * 10.0 * np.log10(snr) + 0.5) / 100.0
    out = np.empty(np.broadcast(snr_db, size).shape)
    snr_db, size = np.broadcast_arrays(snr_db, size)
    for ref in (32, 1458):
        use = (size < _SIZE_THRESHOLD_BYTES) if ref == 32 else (size >= _SIZE_THRESHOLD_BYTES)
        if not use.any():
            continue
        grid, per = _TABLES[mode.table, ref]
        # Below the first point PER = 1, above the last 0 (np.interp holds the ends).
        looked_up = np.interp(snr_db[use], grid, per, left=1.0, right=0.0)
        scaled = -np.expm1(size[use] / ref * np.log1p(-np.minimum(looked_up, 1.0)))
        scaled = np.where(looked_up >= 1.0, 1.0, scaled)
        out[use] = np.where(scaled < 1e-5, 1.0, 1.0 - scaled)
    return out


# O-QPSK ---------------------------------------------------------------------------

_OQPSK_K = np.arange(2, 17)
_OQPSK_COEFF = np.array([(-1) ** k * math.comb(16, k) for k in range(2, 17)], float)


def _oqpsk(mode: Mode, snr: np.ndarray, nbits: np.ndarray) -> np.ndarray:
    snr = np.asarray(snr, dtype=float)
    terms = _OQPSK_COEFF * np.exp(20.0 * snr[..., None] * (1.0 / _OQPSK_K - 1.0))
    ber = (8.0 / 15.0) * (1.0 / 16.0) * terms.sum(axis=-1)
    return (1.0 - np.clip(ber, 0.0, 1.0)) ** nbits


# LoRa -----------------------------------------------------------------------------

#: SF -> (a, b, lowest SNR dB of the fit), coding rate 4/5 (Van den Abeele et al. 2017).
_LORA_FIT = {
    7: (-30.25798896, 0.28570229, -20.0),
    8: (-77.10020378, 0.29933678, -20.0),
    9: (-244.64237268, 0.32227064, -20.0),
    10: (-725.95557882, 0.33393115, -20.0),
    11: (-2109.80642246, 0.34073142, -23.0),
    12: (-4452.36530463, 0.33174696, -26.0),
}


def _lora_model(mode: Mode, snr: np.ndarray, nbits: np.ndarray) -> np.ndarray:
    a, b, low = _LORA_FIT[mode.sf]
    with np.errstate(divide="ignore"):
        snr_db = np.clip(10.0 * np.log10(snr), low, 0.0)
    ber = 10.0 ** (a * np.exp(b * snr_db))
    return (1.0 - ber) ** nbits


_MODELS = {"nist": _nist, "yans": _yans, "table": _table, "oqpsk": _oqpsk, "lora": _lora_model}


def chunk_success(model: str, mode: Mode, snr, nbits) -> np.ndarray:
    """Probability that a chunk of `nbits` bits at linear SINR `snr` is received.

    Args:
        model: An `ERROR_MODELS` name other than ``threshold``.
        mode: The chunk's `Mode`, of a family the model covers.
        snr: Linear SINR (array or scalar), >= 0.
        nbits: Bits in the chunk (array or scalar, broadcast against `snr`), >= 0.

    Returns:
        Success probabilities in [0, 1], the broadcast shape of `snr` and `nbits`.
    """
    if mode.family not in ERROR_MODELS[model] or model == "threshold":
        raise ValueError(f"error model {model!r} does not cover mode {mode.name!r}")
    snr = np.asarray(snr, dtype=float)
    nbits = np.asarray(nbits)
    with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
        return np.clip(_MODELS[model](mode, snr, nbits), 0.0, 1.0)


_CERTAIN_BITS = 1 << 20


@functools.cache
def certain_above(model: str, mode_name: str) -> float:
    """The least linear SINR from which every chunk (up to 2^20 bits) surely succeeds.

    ``chunk_success`` is exactly 1.0 there and above (it never falls with SINR), so a
    receiver above it can skip the evaluation: for ``table``, the top of the AWGN
    tables; for the BER models, where ``(1 - BER)^(2^20)`` rounds to 1.
    """
    mode = MODES[mode_name]
    grid_db = np.arange(-30.0, 80.0, 0.01)
    success = chunk_success(model, mode, 10.0 ** (grid_db / 10.0), _CERTAIN_BITS)
    below = np.flatnonzero(success < 1.0)
    top = grid_db[below[-1] + 1] if below.size else grid_db[0]
    return float(10.0 ** (top / 10.0))


# One chunk at a time ----------------------------------------------------------------
# The reception model evaluates a handful of chunks per event; plain floats cost far
# less than numpy's per-call overhead there. Same formulas as above.

@numba.njit(cache=True, nogil=True)
def table_success(grid, per, offsets, k, snr, nbits):
    """The table model's success of one chunk, on table pair `k` of `packed_tables`.

    The same formulas as `_table` in floats: the SINR rounded to 0.01 dB, the PER
    linear in dB between the points, scaled to the chunk's size. Compiled, so the
    compiled reception (`netsim.reception_kernel`) calls it too.
    """
    size = max(1, nbits // 8)
    if snr > 0.0:
        snr_db = math.floor(100.0 * 10.0 * math.log10(snr) + 0.5) / 100.0
    else:
        snr_db = -math.inf
    ref = 32 if size < _SIZE_THRESHOLD_BYTES else 1458
    t = 2 * k + (0 if ref == 32 else 1)
    lo = offsets[t]
    hi = offsets[t + 1]
    if snr_db < grid[lo]:
        return 0.0
    if snr_db >= grid[hi - 1]:
        return 1.0
    # The last point at or below snr_db (bisect_right - 1).
    a = lo
    b = hi
    while a < b:
        mid = (a + b) // 2
        if snr_db < grid[mid]:
            b = mid
        else:
            a = mid + 1
    i = a - 1
    e = per[i] + (snr_db - grid[i]) * (per[i + 1] - per[i]) / (grid[i + 1] - grid[i])
    if e >= 1.0:
        return 0.0
    if size != ref:
        e = -math.expm1(size / ref * math.log1p(-e))
    return 1.0 if e < 1e-5 else 1.0 - e


def packed_tables(*modes: Mode) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The AWGN tables of `modes` (each with a table), for compiled lookups.

    Returns:
        The grids (dB) and PERs of every mode's 32-byte then 1458-byte table, one after
        the other in two flat arrays, and the offsets of each table in them (table
        ``2 k + j`` of mode ``k`` spans ``offsets[2 k + j]:offsets[2 k + j + 1]``).
    """
    parts = [_TABLES[mode.table, ref] for mode in modes for ref in (32, 1458)]
    offsets = np.cumsum([0] + [grid.size for grid, _ in parts])
    grids = np.concatenate([grid for grid, _ in parts]).astype(float)
    pers = np.concatenate([per for _, per in parts]).astype(float)
    return grids, pers, offsets.astype(np.int64)


def chunk_success_one(model: str, mode: Mode, snr: float, nbits: int) -> float:
    """`chunk_success` for one chunk, as a float (a table mode's fast path)."""
    if model == "table" and mode.table is not None:
        return table_success(*_packed_one(mode), 0, snr, nbits)
    return float(chunk_success(model, mode, snr, nbits))


@functools.cache
def _packed_one(mode: Mode) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return packed_tables(mode)

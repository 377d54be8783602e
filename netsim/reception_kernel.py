"""Frame starts and ends of the error-rate and unit-disk receptions, as compiled loops.

The error-rate reception with ns-3's AWGN tables (the Wi-Fi presets), capture
included: the same rules as the numpy code of `ChunkedSinrReception`, node by node in
the same order, over the nodes a frame reaches. Each frame on the air has a slot, a
row of the slot tables (its status, powers, locks, pending detections); `start` and
`end` read and write those and the receivers' state in place. The frames on the air
and those in their detection window are kept as slot lists in start order.

A chunk's success is `netsim.error_rate.table_success`, the lookup
`netsim.error_rate.chunk_success_one` makes too. The numpy code evaluates more than
``_FEW`` chunks at once with numpy's vector functions and `numpy.interp`, which can
round the last bit of a probability differently; a frame's outcome differs only if
its error draw falls within that bit.

`unit_disk_start` and `unit_disk_end` are `netsim.reception.UnitDiskReception`'s, node
by node. Compiled by numba on first use, cached next to this file.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from netsim.error_rate import table_success

__all__ = ["end", "grown", "slot_tables", "start", "unit_disk_end", "unit_disk_start"]

# Rows of the receivers' float state.
INTF, LOCK_SIG, LOCK_START, CHUNK_START, LOG_SUCCESS = range(5)
# Rows of the receivers' flags.
LOCKED, LOCK_OK, TRANSMITTING = range(3)
# Entries of the parameters.
NOISE, PD_SNR, CERTAIN, PAYLOAD_FROM, HEADER_FROM, RATE, HEADER_RATE, OFDM, DETECTION, \
    HALF_DUPLEX, DETECTION_WINDOW, CAPTURE, CAPTURE_WINDOW = range(13)  # fmt: skip
# Entries of the counts.
N_AIR, N_PENDING = range(2)

# Where the slot tables start in the state tuple the kernels take (after the
# receivers' floats and flags, their lock reasons, the parameters and the tables).
SLOTS_AT = 7

# Reason codes (`netsim.radio`).
_HALF_DUPLEX, _COLLISION, _SINR = 3, 4, 5


def slot_tables(capacity: int, n: int) -> tuple[np.ndarray, ...]:
    """Empty slot tables for `capacity` frames on the air among `n` nodes."""
    return (
        np.zeros((capacity, n), dtype=np.int8),  # status
        np.zeros((capacity, n)),  # power
        np.zeros((capacity, n), dtype=bool),  # lockable
        np.zeros((capacity, n), dtype=bool),  # pending
        np.zeros(capacity),  # start time
        np.zeros(capacity),  # end of the detection window
        np.zeros(capacity, dtype=np.int64),  # the frames on the air, in start order
        np.zeros(capacity, dtype=np.int64),  # those in their window, in start order
        np.zeros(2, dtype=np.int64),  # how many of each
    )


def grown(state: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """`state` with twice the slots: the tables copied, the new rows empty."""
    head, old = state[:SLOTS_AT], state[SLOTS_AT:]
    capacity, n = old[0].shape
    new = slot_tables(2 * capacity, n)
    for table, rows in zip(new[:-1], old[:-1], strict=True):
        table[:capacity] = rows
    new[-1][:] = old[-1]
    return head + new


@numba.njit(cache=True, nogil=True)
def _log(p):
    return math.log(p) if p > 0.0 else -math.inf


@numba.njit(cache=True, nogil=True)
def _chunk_log(snr, begin_s, start_s, now, par, grid, per, off):
    """`ChunkedSinrReception._log_success_few` of one chunk."""
    begin = begin_s - start_s
    end = now - start_s
    payload_from = par[PAYLOAD_FROM]
    total = 0.0
    ofdm = par[OFDM] != 0.0
    if ofdm and begin < payload_from:
        overlap = min(end, payload_from) - max(begin, par[HEADER_FROM])
        bits = int(overlap * par[HEADER_RATE] + 1e-6) if overlap > 0.0 else 0
        if bits > 0:
            total += _log(table_success(grid, per, off, 1, snr, bits))
    overlap = end - max(begin, payload_from)
    if overlap > 0.0:
        if ofdm:
            bits = int(overlap * par[RATE] + 1e-6)
        else:
            bits = math.ceil(overlap * par[RATE] - 1e-6)
        if bits > 0:
            total += _log(table_success(grid, per, off, 0, snr, bits))
    return total


@numba.njit(cache=True, nogil=True)
def _close_chunks(now, touched, fl, nb, par, grid, per, off):
    """The interference is about to change where `touched`: locked receptions end a chunk."""
    noise = par[NOISE]
    certain = par[CERTAIN]
    for i in range(touched.shape[0]):
        if not (touched[i] and nb[LOCKED, i] and nb[LOCK_OK, i]):
            continue
        sig = fl[LOCK_SIG, i]
        snr = sig / (noise + max(fl[INTF, i] - sig, 0.0))
        if snr < certain and fl[LOG_SUCCESS, i] > -math.inf:
            fl[LOG_SUCCESS, i] += _chunk_log(
                snr, fl[CHUNK_START, i], fl[LOCK_START, i], now, par, grid, per, off
            )
        fl[CHUNK_START, i] = now


@numba.njit(cache=True, nogil=True)
def _drop(slots, counts, which, s):
    """Remove slot `s` from `slots`, ``counts[which]`` long, in order; whether it was in."""
    k = counts[which]
    for j in range(k):
        if slots[j] == s:
            for m in range(j, k - 1):
                slots[m] = slots[m + 1]
            counts[which] = k - 1
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _lock(s, i, now, fl, nb, st_power, st_start, st_lockable):
    nb[LOCKED, i] = True
    nb[LOCK_OK, i] = True
    fl[LOCK_SIG, i] = st_power[s, i]
    fl[LOCK_START, i] = st_start[s]
    fl[CHUNK_START, i] = now
    fl[LOG_SUCCESS, i] = 0.0
    st_lockable[s, i] = True


@numba.njit(cache=True, nogil=True)
def _resolve(now, fl, nb, par, st_status, st_power, st_lockable, st_pending, st_start,
             st_detect, pending, counts):  # fmt: skip
    """Decide every detection window that ended by `now` (`ChunkedSinrReception._resolve`)."""
    n = fl.shape[1]
    noise = par[NOISE]
    pd_snr = par[PD_SNR]
    while counts[N_PENDING] > 0 and st_detect[pending[0]] <= now:
        s = pending[0]
        _drop(pending, counts, N_PENDING, s)
        left = counts[N_PENDING]
        at = st_detect[s]
        for i in range(n):
            if not st_pending[s, i]:
                continue
            st_pending[s, i] = False
            power = st_power[s, i]
            snr = power / (noise + max(fl[INTF, i] - power, 0.0))
            passed = snr >= pd_snr
            if left:  # frames still in their windows: only the strongest is tested
                strongest = True
                for j in range(left):
                    o = pending[j]
                    if st_pending[o, i] and power < st_power[o, i]:
                        strongest = False
                        break
                if not strongest:
                    st_status[s, i] = _COLLISION
                    continue
                if not passed:
                    st_status[s, i] = _SINR
                    continue
            elif not passed:
                st_status[s, i] = _SINR
                continue
            _lock(s, i, at, fl, nb, st_power, st_start, st_lockable)
            for j in range(left):
                o = pending[j]
                if st_pending[o, i]:
                    st_status[o, i] = _COLLISION
                    st_pending[o, i] = False


@numba.njit(cache=True, nogil=True)
def start(a, now, s, power, template, reach, touched, fl, nb, lock_reason, par, grid, per,
          off, st_status, st_power, st_lockable, st_pending, st_start, st_detect, on_air,
          pending, counts):  # fmt: skip
    """Frame slot `s` from `a` starts at `now` (`ChunkedSinrReception.start`).

    `power`, `template`, `reach` and `touched` are the sender's row
    (`ChunkedSinrReception._sender_row`).
    """
    n = fl.shape[1]
    _resolve(now, fl, nb, par, st_status, st_power, st_lockable, st_pending, st_start,
             st_detect, pending, counts)  # fmt: skip
    _close_chunks(now, touched, fl, nb, par, grid, per, off)
    half_duplex = par[HALF_DUPLEX] != 0.0
    if half_duplex:
        if nb[LOCKED, a] and nb[LOCK_OK, a]:
            nb[LOCK_OK, a] = False
            lock_reason[a] = _HALF_DUPLEX
        for j in range(counts[N_PENDING]):
            o = pending[j]
            if st_pending[o, a]:
                st_pending[o, a] = False
                st_status[o, a] = _HALF_DUPLEX
    nb[TRANSMITTING, a] = True
    detection = par[DETECTION] != 0.0
    capture = par[CAPTURE]
    st_start[s] = now
    for i in range(n):
        st_status[s, i] = template[i]
        st_power[s, i] = power[i]
        st_lockable[s, i] = False
        st_pending[s, i] = False
        fl[INTF, i] += power[i]
        if not reach[i]:
            continue
        if half_duplex and nb[TRANSMITTING, i]:
            st_status[s, i] = _HALF_DUPLEX
            continue
        if (
            capture > 0.0
            and nb[LOCKED, i]
            and now <= fl[LOCK_START, i] + par[CAPTURE_WINDOW]
            and power[i] > fl[LOCK_SIG, i] * capture
        ):
            # A much stronger frame early in the locked one takes the receiver over:
            # the frames on the air lose it there.
            for j in range(counts[N_AIR]):
                o = on_air[j]
                if st_lockable[o, i]:
                    st_lockable[o, i] = False
                    st_status[o, i] = _COLLISION
            nb[LOCKED, i] = False
        if nb[LOCKED, i]:
            st_status[s, i] = _COLLISION
        elif detection:
            st_pending[s, i] = True
        else:
            _lock(s, i, now, fl, nb, st_power, st_start, st_lockable)
    if detection:
        st_detect[s] = now + par[DETECTION_WINDOW]
        pending[counts[N_PENDING]] = s
        counts[N_PENDING] += 1
    on_air[counts[N_AIR]] = s
    counts[N_AIR] += 1


@numba.njit(cache=True, nogil=True)
def end(a, now, s, draws, fl, nb, lock_reason, par, grid, per, off, st_status, st_power,
        st_lockable, st_pending, st_start, st_detect, on_air, pending, counts):  # fmt: skip
    """Frame slot `s` from `a` ends at `now` (`ChunkedSinrReception.end`).

    Returns:
        Who received it, and its status at every node (new arrays: the slot is free).
    """
    n = fl.shape[1]
    _resolve(now, fl, nb, par, st_status, st_power, st_lockable, st_pending, st_start,
             st_detect, pending, counts)  # fmt: skip
    touched = st_power[s] > 0.0
    _close_chunks(now, touched, fl, nb, par, grid, per, off)
    if _drop(pending, counts, N_PENDING, s):
        for i in range(n):
            if st_pending[s, i]:
                st_status[s, i] = _SINR
                st_pending[s, i] = False
    _drop(on_air, counts, N_AIR, s)
    nb[TRANSMITTING, a] = False
    # The sum of the powers still on the air, in their start order (no drift).
    k = counts[N_AIR]
    if k == 0:
        for i in range(n):
            fl[INTF, i] = 0.0
    else:
        first = on_air[0]
        for i in range(n):
            fl[INTF, i] = st_power[first, i]
        for j in range(1, k):
            o = on_air[j]
            for i in range(n):
                fl[INTF, i] += st_power[o, i]
    ok = np.zeros(n, dtype=np.bool_)
    status = st_status[s].copy()
    for i in range(n):
        if not st_lockable[s, i]:
            continue
        if not nb[LOCK_OK, i]:
            status[i] = lock_reason[i]
        elif draws[i] >= math.exp(fl[LOG_SUCCESS, i]):
            status[i] = _SINR
        else:
            ok[i] = True
        nb[LOCKED, i] = False
    return ok, status


# Unit disk ----------------------------------------------------------------------------

_OK, _RANGE = 0, 1


@numba.njit(cache=True, nogil=True)
def unit_disk_start(a, now, recv, intf, locked, lock_ok, lock_reason, n_intf, transmitting,
                    deaf_until, deaf_s, half_duplex):  # fmt: skip
    """`netsim.reception.UnitDiskReception._start` of a frame from `a` (rows `recv`, `intf`).

    Returns:
        The frame's status and lockable mask (new arrays).
    """
    n = recv.shape[0]
    status = np.empty(n, dtype=np.int8)
    lockable = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        status[i] = _OK if recv[i] or i == a else _RANGE
        if recv[i]:
            deaf = transmitting[i] or (deaf_s > 0.0 and deaf_until[i] > now)
            if half_duplex and deaf:
                status[i] = _HALF_DUPLEX
            elif n_intf[i] > 0:
                status[i] = _COLLISION
            else:
                lockable[i] = True
        # This signal destroys every reception it reaches (INET: no capture).
        if intf[i] and locked[i] and lock_ok[i]:
            lock_ok[i] = False
            lock_reason[i] = _COLLISION
        if lockable[i]:
            locked[i] = True
            lock_ok[i] = True
        if intf[i]:
            n_intf[i] += 1
    return status, lockable


@numba.njit(cache=True, nogil=True)
def unit_disk_end(status, lockable, intf, locked, lock_ok, lock_reason, n_intf):
    """`netsim.reception.UnitDiskReception.end` after `_sent`: returns who kept the frame."""
    n = status.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if intf[i]:
            n_intf[i] -= 1
        if lockable[i]:
            if lock_ok[i]:
                ok[i] = True
            else:
                status[i] = lock_reason[i]
            locked[i] = False
    return ok

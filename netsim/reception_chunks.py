"""SINR reception with an error-rate model: chunks, preamble detection and capture, as ns-3.

The ``sinr`` level with ``phy.error_model`` other than ``threshold`` (pure numpy, no
SimPy). Received power, fading, sensitivity, half-duplex and carrier sense are those of
`netsim.reception.SinrReception`; what differs is how a frame's fate is decided:

- **Chunks.** While a receiver is locked onto a frame, every start or end of any
  other signal closes a chunk of constant SINR. Each chunk's success probability comes
  from `netsim.error_rate.chunk_success` with the bits the chunk carries, and the
  frame succeeds with the product over its chunks (ns-3's InterferenceHelper). OFDM
  frames are evaluated as ns-3 does: the 16 us training preamble carries no bits, the
  4 us SIGNAL field before the payload is decoded at 6 Mb/s, the payload at the
  frame's mode; O-QPSK and LoRa frames are evaluated from their first symbol at the
  mode's rate. One uniform draw per frame and receiver, from the sender's error
  stream (a vector of ``n_nodes`` draws per frame, so frame m of a sender sees the
  same draws whatever else happened), decides against that product.
- **Preamble detection** (with ``phy.preamble_detection_dbm``; ns-3's
  ThresholdPreambleDetectionModel): a frame that reaches a free receiver at or above
  the detection power opens a 4 us detection window. When the window ends, the
  strongest frame still contending at that receiver is tested, its SINR at that
  moment against ``preamble_detection_snr_db``; if it passes the receiver locks onto it
  and drops the others, if it fails it is dropped and the others go on. A frame that
  is not the strongest when its window ends is dropped. So two frames that start in
  the same slot at equal power are both lost, and a stronger one that arrives within
  4 us takes over, as in ns-3.
- **Locking.** Without preamble detection a free receiver locks at once onto a frame
  at or above the sensitivity (and, with ``phy.lock_sinr_db``, whose SINR at arrival
  exceeds it: ns-3's LR-WPAN locks above -5 dB). A locked receiver keeps its frame:
  later frames only add interference, unless ``phy.capture_margin_db`` is set and a
  frame stronger by that margin arrives within ``phy.capture_window_s`` of the
  locked frame's start (ns-3's SimpleFrameCaptureModel), which then takes over.

Known differences from ns-3 (each documented in docs/DESIGN.md): a SIGNAL field that
fails does not free the receiver early (one draw at the end, with the same success
probability). ns-3's LR-WPAN evaluates each chunk with the interference present at its
end, so that an interferer ending inside a chunk is ignored for it; here every chunk
sees its own interference unless ``phy.chunks`` is ``starts_and_end``, which is ns-3's
rule.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from netsim import reception_kernel as kernel
from netsim.error_rate import (
    MODES,
    certain_above,
    chunk_success,
    chunk_success_one,
    packed_tables,
)
from netsim.phy import Fading, db_to_linear, dbm_to_mw
from netsim.radio import COLLISION, HALF_DUPLEX, SINR
from netsim.reception import RECEPTIONS, Frame, Reception, SinrReception

if TYPE_CHECKING:
    from collections.abc import Sequence

    from netsim.config import ChannelConfig

__all__ = [
    "DETECTION_WINDOW_S",
    "OFDM_SIGNAL_S",
    "ChunkedSinrReception",
    "reception_class",
]

DETECTION_WINDOW_S = 4e-6
"""ns-3's preamble-detection time: the test is made this long after a frame starts."""

OFDM_SIGNAL_S = 4e-6
"""The OFDM SIGNAL (L-SIG) field, just before the payload, decoded at 6 Mb/s."""

#: Up to this many receivers with a chunk in doubt are evaluated one by one (floats).
_FEW = 8


def _log(p: float) -> float:
    return math.log(p) if p > 0.0 else -math.inf


#: A pair is in range if a 100-byte frame without interference gets through this often.
LINK_SUCCESS = 0.01
LINK_PAYLOAD_BYTES = 100


def reception_class(config: ChannelConfig) -> type[Reception]:
    """The reception model a configuration selects."""
    if config.reception == "sinr" and config.phy.error_model != "threshold":
        return ChunkedSinrReception
    return RECEPTIONS[config.reception]


class ChunkedSinrReception(SinrReception):
    """The ``sinr`` level decided by an error-rate model over constant-SINR chunks.

    A channel with ns-3's AWGN tables, without nearest-first arrival, a lock SINR,
    LR-WPAN's chunk rule or a Tx-to-Rx turnaround (the Wi-Fi presets, with fading and
    capture or without), runs its frames' starts and ends as compiled loops
    (`netsim.reception_kernel`); every other configuration, and every one when
    `reference` is set, runs the numpy code below.

    Attributes:
        reference: Class flag: the numpy code for every configuration (the compiled
            loops are tested against it).
    """

    reference = False

    def __init__(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> None:
        assert streams is not None
        phy = config.phy
        n = distances_m.shape[0]
        self.model = phy.error_model
        self.mode = MODES[phy.mode]
        self.header_mode = MODES["ofdm-6mbps"]
        self.ofdm = self.mode.family == "ofdm"
        self.payload_offset_s = config.preamble_s if self.ofdm else 0.0
        certain = certain_above(self.model, self.mode.name)
        if self.ofdm:
            certain = max(certain, certain_above(self.model, self.header_mode.name))
        self.certain_snr = certain
        self._one_payload = functools.partial(chunk_success_one, self.model, self.mode)
        self._one_header = functools.partial(chunk_success_one, self.model, self.header_mode)
        super().__init__(config, distances_m, streams)
        self._error_rngs = streams[2 * n + 1 : 3 * n + 1]
        self.detection = phy.preamble_detection_dbm is not None
        self.pd_snr = db_to_linear(phy.preamble_detection_snr_db)
        self.lock_snr = None if phy.lock_sinr_db is None else db_to_linear(phy.lock_sinr_db)
        # ns-3's LrWpanPhy closes a chunk only at a signal's start or its own frame's end.
        self.chunks_at_starts = phy.chunks == "starts_and_end"
        # ns-3's LrWpanPhy: its CCA is busy while it is locked onto a frame (BUSY_RX).
        self.cca_locked = phy.cca_locked
        margin = phy.capture_margin_db
        self.capture = None if margin is None else db_to_linear(margin)
        self.capture_window_s = phy.capture_window_s
        self.lock_start = np.zeros(n)
        # Frames that start at one instant reach a receiver nearest sender first.
        self.nearest_first = phy.arrival_order == "distance"
        self._dist = distances_m.copy() if self.nearest_first else None
        self.lock_dist = np.zeros(n)
        self.chunk_start = np.zeros(n)
        self.log_success = np.zeros(n)
        self._pending: list[Frame] = []
        # ns-3's YANS channel drops a Wi-Fi signal below the sensitivity before the PHY:
        # it is not even interference there.
        self.cut_mw = dbm_to_mw(phy.sensitivity_dbm) if self.ofdm else 0.0
        # Without fading a sender's powers and what follows from them are the same for
        # every frame it sends (`_sender_row`), until it moves.
        self._static = type(self._fading) is Fading
        self._static_rows: dict[int, tuple[np.ndarray, ...]] = {}
        self._state: tuple[np.ndarray, ...] | None = None
        if self._compiles():
            self._compiled_state()

    def _compiles(self) -> bool:
        """Whether this configuration's frames run in `netsim.reception_kernel`."""
        tables = self.mode.table is not None and (
            not self.ofdm or self.header_mode.table is not None
        )
        return (
            not self.reference
            and self.model == "table"
            and tables
            and not self.nearest_first
            and self.lock_snr is None
            and not self.chunks_at_starts
            and not self.cca_locked
            and self.deaf_s == 0.0
        )

    def _compiled_state(self, capacity: int = 8) -> None:
        """The receivers' state, the slot tables and the parameters of the kernel."""
        n = self.n
        fl = np.zeros((5, n))
        nb = np.zeros((3, n), dtype=bool)
        # The same state under its usual names (views).
        self.interference = fl[kernel.INTF]
        self.lock_sig = fl[kernel.LOCK_SIG]
        self.lock_start = fl[kernel.LOCK_START]
        self.chunk_start = fl[kernel.CHUNK_START]
        self.log_success = fl[kernel.LOG_SUCCESS]
        self.locked = nb[kernel.LOCKED]
        self.lock_ok = nb[kernel.LOCK_OK]
        self.transmitting = nb[kernel.TRANSMITTING]
        par = np.zeros(13)
        par[kernel.NOISE] = self.thresholds.noise_mw
        par[kernel.PD_SNR] = self.pd_snr
        par[kernel.CERTAIN] = self.certain_snr
        par[kernel.PAYLOAD_FROM] = self.payload_offset_s
        par[kernel.HEADER_FROM] = self.payload_offset_s - OFDM_SIGNAL_S
        par[kernel.RATE] = self.mode.rate_bps
        par[kernel.HEADER_RATE] = self.header_mode.rate_bps
        par[kernel.OFDM] = self.ofdm
        par[kernel.DETECTION] = self.detection
        par[kernel.HALF_DUPLEX] = self.half_duplex
        par[kernel.DETECTION_WINDOW] = DETECTION_WINDOW_S
        par[kernel.CAPTURE] = 0.0 if self.capture is None else self.capture
        par[kernel.CAPTURE_WINDOW] = self.capture_window_s
        grid, per, offsets = packed_tables(self.mode, self.header_mode)
        head = (fl, nb, self.lock_reason, par, grid, per, offsets)
        self._state = head + kernel.slot_tables(capacity, n)
        self._free = list(range(capacity - 1, -1, -1))

    def _grow(self) -> None:
        """Twice the slots: the tables copied, the new slots free."""
        assert self._state is not None
        capacity = self._state[kernel.SLOTS_AT].shape[0]
        self._state = kernel.grown(self._state)
        self._free = list(range(2 * capacity - 1, capacity - 1, -1))

    # Links: who is in range -------------------------------------------------------

    def _links(self, config, distances_m, streams):  # noqa: D102
        # The parent computes the powers and thresholds; its threshold notion of range
        # does not apply here.
        super()._links(config, distances_m, streams)
        self._link_airtime_s = config.frame_airtime_s(LINK_PAYLOAD_BYTES + config.header_bytes)
        return self._reachable(self.power_mw)

    def update_row(self, a: int, distances_m: np.ndarray) -> np.ndarray:  # noqa: D102
        self._static_rows.pop(a, None)
        if self._dist is not None:
            self._dist[a] = distances_m
            self._dist[:, a] = distances_m
        return super().update_row(a, distances_m)

    def _reachable(self, power: np.ndarray) -> np.ndarray:
        """Pairs whose mean power passes the floors and gets a 100-byte frame through."""
        th = self.thresholds
        strong = power >= dbm_to_mw(th.rx_floor_dbm)
        if th.preamble_snr is not None:
            strong &= power >= th.noise_mw * th.preamble_snr
        success = self._clean_success(power / th.noise_mw, self._link_airtime_s)
        return strong & (success >= LINK_SUCCESS)

    def _row_in_range(self, a: int) -> np.ndarray:
        return self._reachable(self.power_mw[a])

    def _clean_success(self, snr: np.ndarray, airtime_s: float) -> np.ndarray:
        """Success probability of a frame of `airtime_s` at constant linear `snr`."""
        start = self.payload_offset_s - OFDM_SIGNAL_S if self.ofdm else 0.0
        return np.exp(self._log_success(snr, np.full(snr.shape, start), airtime_s, 0.0))

    def _log_success(
        self, snr: np.ndarray, begin: np.ndarray, end: float | np.ndarray, frame_start
    ) -> np.ndarray:
        """Log success of the part [begin, end) (seconds after each frame's start)."""
        rel_begin = begin - frame_start
        rel_end = end - frame_start
        total = np.zeros(np.shape(snr))
        payload_from = self.payload_offset_s
        if self.ofdm:
            header_from = payload_from - OFDM_SIGNAL_S
            overlap = np.clip(
                np.minimum(rel_end, payload_from) - np.maximum(rel_begin, header_from), 0.0, None
            )
            bits = np.floor(overlap * self.header_mode.rate_bps + 1e-6)
            if np.any(bits > 0):
                with np.errstate(divide="ignore"):
                    success = chunk_success(self.model, self.header_mode, snr, bits)
                    # A chunk without a bit of this part costs nothing (a table
                    # model would price it as one byte).
                    total = total + np.where(bits > 0, np.log(success), 0.0)
        overlap = np.clip(rel_end - np.maximum(rel_begin, payload_from), 0.0, None)
        # ns-3: whole bits in an OFDM chunk, and a started bit counts in LR-WPAN.
        if self.ofdm:
            bits = np.floor(overlap * self.mode.rate_bps + 1e-6)
        else:
            bits = np.ceil(overlap * self.mode.rate_bps - 1e-6)
        if np.any(bits > 0):
            with np.errstate(divide="ignore"):
                success = chunk_success(self.model, self.mode, snr, bits)
                total = total + np.where(bits > 0, np.log(success), 0.0)
        return total

    # Events -----------------------------------------------------------------------

    def _close_chunks(self, now: float, touched: np.ndarray) -> None:
        """The interference is about to change at `touched`: their receptions end a chunk."""
        active = (self.locked & self.lock_ok & touched).nonzero()[0]
        if active.size == 0:
            return
        sig = self.lock_sig[active]
        noise = self.thresholds.noise_mw
        snr = sig / (noise + np.maximum(self.interference[active] - sig, 0.0))
        # A chunk at or above certain_snr succeeds with probability exactly 1, and a
        # frame whose success is already 0 stays lost: neither needs evaluating.
        doubt = (snr < self.certain_snr) & (self.log_success[active] > -np.inf)
        count = int(np.count_nonzero(doubt))
        if count > _FEW:
            some = active[doubt]
            with np.errstate(divide="ignore"):
                self.log_success[some] += self._log_success(
                    snr[doubt], self.chunk_start[some], now, self.lock_start[some]
                )
        elif count:
            some = active[doubt]
            self.log_success[some] += self._log_success_few(
                snr[doubt].tolist(), self.chunk_start[some].tolist(),
                self.lock_start[some].tolist(), now,
            )  # fmt: skip
        self.chunk_start[active] = now

    def _log_success_few(
        self, snrs: list[float], begins: list[float], starts: list[float], now: float
    ) -> list[float]:
        """`_log_success` of a few chunks, in plain floats.

        numpy's per-call cost is the larger part for a few values; the bits are counted
        as `_log_success` counts them.
        """
        one = self._one_payload
        header = self._one_header
        payload_from = self.payload_offset_s
        header_from = payload_from - OFDM_SIGNAL_S
        rate = self.mode.rate_bps
        header_rate = self.header_mode.rate_bps
        ofdm = self.ofdm
        out = []
        for snr, begin_s, start_s in zip(snrs, begins, starts, strict=True):
            begin = begin_s - start_s
            end = now - start_s
            total = 0.0
            if ofdm and begin < payload_from:
                overlap = min(end, payload_from) - max(begin, header_from)
                bits = int(overlap * header_rate + 1e-6) if overlap > 0.0 else 0
                if bits > 0:
                    total += _log(header(snr, bits))
            overlap = end - max(begin, payload_from)
            if overlap > 0.0:
                if ofdm:
                    bits = int(overlap * rate + 1e-6)
                else:
                    bits = math.ceil(overlap * rate - 1e-6)
                if bits > 0:
                    total += _log(one(snr, bits))
            out.append(total)
        return out

    def _lock(self, frame: Frame, nodes: np.ndarray, now: float) -> None:
        self.locked[nodes] = True
        self.lock_ok[nodes] = True
        self.lock_sig[nodes] = frame.power[nodes]
        self.lock_start[nodes] = frame.start_s
        if self._dist is not None:
            self.lock_dist[nodes] = self._dist[frame.sender, nodes]
        self.chunk_start[nodes] = now
        self.log_success[nodes] = 0.0
        frame.lockable[nodes] = True

    def _resolve(self, now: float) -> None:
        """Decide every detection window that ended by `now` (state unchanged since)."""
        # Windows are equally long and open in start order: the list is sorted.
        pending = self._pending
        while pending and pending[0].detect_at <= now:
            frame = pending.pop(0)
            idx = frame.pending.nonzero()[0]
            frame.pending[:] = False
            if idx.size == 0:
                continue
            power = frame.power[idx]
            noise = self.thresholds.noise_mw
            snr = power / (noise + np.maximum(self.interference[idx] - power, 0.0))
            passed = snr >= self.pd_snr
            if pending:  # frames still in their windows: only the strongest is tested
                strongest = np.ones(idx.size, dtype=bool)
                for other in pending:
                    strongest &= ~other.pending[idx] | (power >= other.power[idx])
                passed &= strongest
                frame.status[idx[~strongest]] = COLLISION
                frame.status[idx[strongest & ~passed]] = SINR
            else:
                frame.status[idx[~passed]] = SINR
            won = idx[passed]
            if won.size:
                self._lock(frame, won, frame.detect_at)
                for other in pending:
                    dropped = won[other.pending[won]]
                    other.status[dropped] = COLLISION
                    other.pending[dropped] = False

    def start(self, frame: Frame) -> None:
        """The frame starts: chunks close, then it contends, locks or is only interference."""
        state = self._state
        if state is None:
            self._start_reference(frame)
            return
        a = frame.sender
        row = self._static_rows.get(a)
        if row is None:
            row = self._sender_row(a)
        power, touched, template, reach, detect = row
        if not self._free:
            self._grow()
            state = self._state
        slot = self._free.pop()
        kernel.start(a, frame.start_s, slot, power, template, reach, touched, *state)
        frame.slot = slot
        frame.power = power
        frame.detect = detect

    def end(self, frame: Frame) -> np.ndarray:
        """The frame ends: its receivers draw against the product of its chunks."""
        state = self._state
        if state is None:
            return self._end_reference(frame)
        draws = self._error_rngs[frame.sender].random(self.n)
        ok, frame.status = kernel.end(frame.sender, frame.end_s, frame.slot, draws, *state)
        self._free.append(frame.slot)
        return ok

    def _start_reference(self, frame: Frame) -> None:
        now = frame.start_s
        a = frame.sender
        static = self._static_rows.get(a) if self._static else None
        if static is None:
            static = self._sender_row(a)
        power, touched, template, reach, detect_base = static
        self._resolve(now)
        self._close_chunks(now, touched)
        if self.half_duplex:
            if self.locked[a] and self.lock_ok[a]:
                self.lock_ok[a] = False
                self.lock_reason[a] = HALF_DUPLEX
            if self.nearest_first:
                # Frames of this instant reach `a` after their flight time, when it is
                # already on the air: it could take none of them.
                for other in self._on_air:
                    if other.start_s == now and other.status[a] in (COLLISION, SINR):
                        other.status[a] = HALF_DUPLEX
            for other in self._pending:
                if other.pending[a]:
                    other.pending[a] = False
                    other.status[a] = HALF_DUPLEX
        self.transmitting[a] = True
        th = self.thresholds
        status = template.copy()
        rest = reach.copy()
        if self.half_duplex:
            hd = rest & self._deaf(frame)
            status[hd] = HALF_DUPLEX
            rest &= ~hd
        frame.status = status
        frame.power = power
        frame.lockable = np.zeros(self.n, dtype=bool)
        frame.pending = np.zeros(self.n, dtype=bool)
        if self.capture is not None:
            self._capture(frame, rest, now)
        if self.nearest_first:
            self._arrives_first(frame, rest, now)
        busy = rest & self.locked
        status[busy] = COLLISION
        cand = rest & ~self.locked
        self.interference = self.interference + power
        if self.detection:
            frame.detect_at = now + DETECTION_WINDOW_S
            frame.pending = cand
            self._pending.append(frame)
        else:
            if self.lock_snr is not None:
                before = self.interference - power
                if self.nearest_first:
                    before = before - self._later_at_instant(a, now)
                snr = power / (th.noise_mw + np.maximum(before, 0.0))
                low = cand & ~(snr > self.lock_snr)
                status[low] = SINR
                cand &= ~low
            self._lock(frame, cand, now)
        frame.detect = detect_base | frame.lockable if self.cca_locked else detect_base
        self._on_air[frame] = None

    def _sender_row(self, a: int) -> tuple[np.ndarray, ...]:
        """What a frame from `a` brings, whatever the receivers' states.

        Its powers (one draw of the fading), where it is a signal, the reception status
        it starts with, the receivers strong enough to contend for it, where it is
        detected. Without fading these are the same for every frame of `a`: kept until `a`
        moves (`update_row`). The arrays are shared, so they are never written.
        """
        power = self._fading.apply(self.power_mw[a], self._fade_rngs[a])
        if self.cut_mw > 0.0:
            power = np.where(power >= self.cut_mw, power, 0.0)
        strong = power >= self.rx_floor_mw
        template = self._weak_status(a, strong)
        detect = power >= self.thresholds.cca_mw
        detect[a] = True
        row = (power, power > 0.0, template, strong & self.not_self[a], detect)
        if self._static:
            self._static_rows[a] = row
        return row

    def _arrives_first(self, frame: Frame, rest: np.ndarray, now: float) -> None:
        """A frame that started this instant from a nearer sender arrives first.

        Receivers locked this very instant onto a frame from a farther sender (ns-3:
        it would arrive a few nanoseconds later) drop that one and are free for this.
        """
        assert self._dist is not None
        switch = rest & self.locked & (self.lock_start == now)
        switch &= self._dist[frame.sender] < self.lock_dist
        self._release(switch)

    def _later_at_instant(self, a: int, now: float) -> np.ndarray:
        """Per receiver, the power of frames started this instant by farther senders."""
        assert self._dist is not None
        later = np.zeros(self.n)
        for other in self._on_air:
            if other.start_s == now:
                later += np.where(self._dist[other.sender] > self._dist[a], other.power, 0.0)
        return later

    def _capture(self, frame: Frame, rest: np.ndarray, now: float) -> None:
        """A much stronger frame early in a locked one takes the receiver over."""
        locked = rest & self.locked
        if not locked.any():
            return
        early = now <= self.lock_start + self.capture_window_s
        switch = locked & early & (frame.power > self.lock_sig * self.capture)
        self._release(switch)

    def _release(self, switch: np.ndarray) -> None:
        """Receivers in `switch` leave the frame they were locked onto: a collision there."""
        if not switch.any():
            return
        for old in self._on_air:
            lost = old.lockable & switch
            old.lockable &= ~lost
            old.status[lost] = COLLISION
        self.locked[switch] = False

    def _end_reference(self, frame: Frame) -> np.ndarray:
        now = frame.end_s
        self._resolve(now)
        self._close_chunks(now, frame.lockable if self.chunks_at_starts else frame.power > 0.0)
        if frame in self._pending:
            self._pending.remove(frame)
            frame.status[frame.pending] = SINR
            frame.pending[:] = False
        del self._on_air[frame]
        self._sent(frame)
        self._recompute_interference()
        mine = frame.lockable
        draws = self._error_rngs[frame.sender].random(self.n)
        status = frame.status
        failed = mine & ~self.lock_ok
        status[failed] = self.lock_reason[failed]
        ok = mine & self.lock_ok
        kept = ok.nonzero()[0]
        errors = kept[draws[kept] >= np.exp(self.log_success[kept])]
        status[errors] = SINR
        ok[errors] = False
        self.locked[mine] = False
        return ok

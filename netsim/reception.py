"""Reception models: ideal, unit disk (INET), SINR (pure numpy, no SimPy).

A model decides, for every frame, what happens at every node when the frame starts
(`Reception.start`: who could receive it, who is busy, who senses it) and when it ends
(`Reception.end`: who received it, and why each other node did not). It also says which
pairs of nodes are in range (`Reception.in_range`), which sets the neighbours.

Outcomes are per-node reason codes (`netsim.radio.OK`, ``RANGE``...), so one frame is
a handful of vector operations whatever the number of nodes.

Models are registered by name in `RECEPTIONS`; `RECEPTION_MODELS` is the tuple of
names the configuration accepts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from netsim import reception_kernel as kernel
from netsim.phy import FADINGS, db_to_linear, dbm_to_mw, rx_power_mw, shadowing_db
from netsim.radio import COLLISION, HALF_DUPLEX, OK, RANGE, SENSITIVITY, SINR

if TYPE_CHECKING:
    from collections.abc import Sequence

    from netsim.config import ChannelConfig, PhyConfig

__all__ = [
    "RECEPTIONS",
    "RECEPTION_MODELS",
    "Frame",
    "IdealReception",
    "Reception",
    "SinrReception",
    "SinrThresholds",
    "UnitDiskReception",
]


class Frame:
    """One frame on the air, with its outcome at every node as the models fill it in.

    Attributes:
        sender: Transmitting node.
        message: The transmitter's message this frame belongs to.
        kept: Loss-model mask drawn at the frame start (True = not lost).
        status: Per node, the reason code so far (``OK`` while receivable).
        lockable: Mask of the nodes that locked onto (started receiving) this frame.
        detect: Mask of the nodes whose carrier sense this frame makes busy.
        sensed: Carrier sense has counted this frame.
        ended: The frame has ended.
        index: The frame's index in the run, as the medium's observer numbered it.
        intf: unit_disk: mask of the nodes this frame interferes at.
        power: sinr: received power at every node, in mW.
        start_s: When the frame starts on the air.
        end_s: When it ends.
        pending: sinr with an error model: the nodes where it still contends for
            preamble detection.
        detect_at: sinr with an error model: when its detection window ends.
        slot: sinr with an error model, compiled: its row of the slot tables
            (`netsim.reception_kernel`), where its lockable and pending masks are
            kept instead of on the frame.
    """

    __slots__ = (
        "detect",
        "detect_at",
        "end_s",
        "ended",
        "index",
        "intf",
        "kept",
        "lockable",
        "message",
        "pending",
        "power",
        "sender",
        "sensed",
        "slot",
        "start_s",
        "status",
    )

    def __init__(self, sender: int, message: object, kept: np.ndarray) -> None:
        self.sender = sender
        self.message = message
        self.kept = kept
        self.sensed = False
        self.ended = False


class Reception:
    """Base of the reception models.

    Args:
        config: Channel parameters.
        distances_m: ``(n, n)`` distance matrix.
        streams: The contention streams (see `netsim.medium`); ``None`` on the default
            level, where only `in_range` is used.

    Attributes:
        in_range: ``(n, n)`` mask, False on the diagonal: pairs that can receive
            each other's frames.
        transmitting: Per node, whether it has a frame on the air.

    Subclasses fill in ``_links`` (which pairs are in range; called once by this
    constructor), `start` and `end`. This base class is the ideal model: within
    ``range_m`` every frame is received, carrier sense within the detection range.
    """

    def __init__(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> None:
        n = distances_m.shape[0]
        self.n = n
        self.config = config
        self.in_range = self._links(config, distances_m, streams)
        np.fill_diagonal(self.in_range, False)
        self.transmitting = np.zeros(n, dtype=bool)

    def update_row(self, a: int, distances_m: np.ndarray) -> np.ndarray:
        """Node `a` has moved: redo its row of links from its distances; return it.

        Only sender rows are read when a frame starts, so a mobile medium calls this
        for the sender at each frame's start.
        """
        config = self.config
        self.detect_mask = _writable(self.detect_mask)
        self.detect_mask[a] = distances_m <= config.effective_detection_range_m
        self.detect_mask[a, a] = True
        return self._set_row(a, distances_m <= config.range_m)

    def _set_row(self, a: int, row: np.ndarray) -> np.ndarray:
        self.in_range = _writable(self.in_range)
        row[a] = False
        self.in_range[a] = row
        return row

    def _links(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> np.ndarray:
        self.detect_mask = distances_m <= config.effective_detection_range_m
        np.fill_diagonal(self.detect_mask, True)
        return distances_m <= config.range_m

    def start(self, frame: Frame) -> None:
        """The frame starts: set its status, lockable and detect masks."""
        a = frame.sender
        recv = self.in_range[a]
        frame.status = np.where(recv, OK, RANGE).astype(np.int8)
        frame.lockable = recv
        frame.detect = self.detect_mask[a]
        self.transmitting[a] = True

    def end(self, frame: Frame) -> np.ndarray:
        """The frame ends: return the mask of nodes that received it; update its status."""
        self.transmitting[frame.sender] = False
        return frame.lockable.copy()


class IdealReception(Reception):
    """No collisions, no half-duplex: every in-range node receives every frame."""


class _LockingReception(Reception):
    """A receiver locks onto one frame at a time; half-duplex if configured."""

    def __init__(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> None:
        super().__init__(config, distances_m, streams)
        n = self.n
        self.half_duplex = config.half_duplex
        # 802.15.4: after its own frame a radio hears nothing for its Tx-to-Rx turnaround.
        mac = config.mac
        self.deaf_s = mac.rx_turnaround_s if mac.kind == "csma_802154" else 0.0
        self.deaf_until = np.full(n, -np.inf)
        self.locked = np.zeros(n, dtype=bool)
        self.lock_ok = np.zeros(n, dtype=bool)
        self.lock_reason = np.zeros(n, dtype=np.int8)

    def start(self, frame: Frame) -> None:
        """The frame starts: a half-duplex sender loses what it was receiving."""
        a = frame.sender
        if self.half_duplex and self.locked[a] and self.lock_ok[a]:
            self.lock_ok[a] = False
            self.lock_reason[a] = HALF_DUPLEX
        self._start(a, frame)
        self.transmitting[a] = True

    def _start(self, a: int, frame: Frame) -> None:
        raise NotImplementedError

    def _deaf(self, frame: Frame) -> np.ndarray:
        """Nodes that cannot receive a frame starting now: on the air, or turning round."""
        if self.deaf_s > 0.0:
            return self.transmitting | (self.deaf_until > frame.start_s)
        return self.transmitting

    def _sent(self, frame: Frame) -> None:
        """The sender's frame has left the air."""
        self.transmitting[frame.sender] = False
        if self.deaf_s > 0.0:
            self.deaf_until[frame.sender] = frame.end_s + self.deaf_s

    def _settle(self, frame: Frame) -> np.ndarray:
        """Release the frame's receivers; return who kept it (reasons into status)."""
        mine = frame.lockable
        status = frame.status
        failed = mine & ~self.lock_ok
        status[failed] = self.lock_reason[failed]
        return mine & self.lock_ok


class UnitDiskReception(_LockingReception):
    """INET unit disk: receivable within range_m, any overlap destroys both frames.

    A frame interferes within the interference range and is sensed within the
    detection range. A receiver locks onto the first receivable signal that finds
    it free (not transmitting, no interfering signal on the air).

    A frame's start and end run as compiled loops (`netsim.reception_kernel`).

    Attributes:
        reference: Class flag: the numpy code instead (the loops are tested against it).
    """

    reference = False

    def __init__(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> None:
        super().__init__(config, distances_m, streams)
        self.intf_mask = distances_m <= config.effective_interference_range_m
        np.fill_diagonal(self.intf_mask, False)
        self.n_intf = np.zeros(self.n, dtype=np.int32)

    def update_row(self, a: int, distances_m: np.ndarray) -> np.ndarray:  # noqa: D102
        self.intf_mask = _writable(self.intf_mask)
        self.intf_mask[a] = distances_m <= self.config.effective_interference_range_m
        self.intf_mask[a, a] = False
        return super().update_row(a, distances_m)

    def _start(self, a: int, frame: Frame) -> None:
        if self.reference:
            self._start_reference(a, frame)
            return
        intf = self.intf_mask[a]
        frame.status, frame.lockable = kernel.unit_disk_start(
            a, frame.start_s, self.in_range[a], intf, self.locked, self.lock_ok,
            self.lock_reason, self.n_intf, self.transmitting, self.deaf_until, self.deaf_s,
            self.half_duplex,
        )  # fmt: skip
        frame.intf = intf
        frame.detect = self.detect_mask[a]

    def _start_reference(self, a: int, frame: Frame) -> None:
        recv = self.in_range[a]
        intf = self.intf_mask[a]
        status = np.where(recv, OK, RANGE).astype(np.int8)
        status[a] = OK
        rest = recv
        if self.half_duplex:
            hd = recv & self._deaf(frame)
            status[hd] = HALF_DUPLEX
            rest = recv & ~hd
        busy = rest & (self.n_intf > 0)
        status[busy] = COLLISION
        # This signal destroys every reception it reaches (INET: no capture).
        hit = intf & self.locked & self.lock_ok
        self.lock_ok[hit] = False
        self.lock_reason[hit] = COLLISION
        lockable = rest & ~busy
        self.locked[lockable] = True
        self.lock_ok[lockable] = True
        self.n_intf[intf] += 1
        frame.status = status
        frame.lockable = lockable
        frame.intf = intf
        frame.detect = self.detect_mask[a]

    def end(self, frame: Frame) -> np.ndarray:
        """The frame ends: it stops interfering; its receivers keep it unless hit."""
        self._sent(frame)
        if not self.reference:
            return kernel.unit_disk_end(
                frame.status, frame.lockable, frame.intf, self.locked, self.lock_ok,
                self.lock_reason, self.n_intf,
            )  # fmt: skip
        self.n_intf[frame.intf] -= 1
        ok = self._settle(frame)
        self.locked[frame.lockable] = False
        return ok


@dataclass(frozen=True)
class SinrThresholds:
    """The sinr level's reception thresholds, all derived from `PhyConfig` here only.

    Attributes:
        noise_mw: Thermal noise power.
        rx_floor_dbm: Least received power for a frame to be received: the
            sensitivity, raised to the preamble-detection power when that is set.
        link_snr_db: Least mean SNR for a pair to be in range: the SINR threshold,
            raised to the preamble-detection SNR when that is set.
        preamble_snr: Linear SINR the frame start needs, or None without preamble
            detection.
        sinr: Linear SINR the whole frame needs.
        cca_mw: Carrier-sense power threshold.
    """

    noise_mw: float
    rx_floor_dbm: float
    link_snr_db: float
    preamble_snr: float | None
    sinr: float
    cca_mw: float

    @classmethod
    def from_phy(cls, phy: PhyConfig) -> SinrThresholds:
        """Derive the thresholds from the physical-layer parameters."""
        rx_floor_dbm = phy.sensitivity_dbm
        link_snr_db = phy.sinr_threshold_db
        preamble_snr = None
        if phy.preamble_detection_dbm is not None:
            rx_floor_dbm = max(rx_floor_dbm, phy.preamble_detection_dbm)
            link_snr_db = max(link_snr_db, phy.preamble_detection_snr_db)
            preamble_snr = db_to_linear(phy.preamble_detection_snr_db)
        return cls(
            noise_mw=dbm_to_mw(phy.noise_dbm()),
            rx_floor_dbm=rx_floor_dbm,
            link_snr_db=link_snr_db,
            preamble_snr=preamble_snr,
            sinr=db_to_linear(phy.sinr_threshold_db),
            cca_mw=dbm_to_mw(phy.cca_threshold_dbm),
        )

    def in_range(self, power_mw: np.ndarray) -> np.ndarray:
        """Pairs whose mean power (no fading, no interference) passes every threshold."""
        return (power_mw >= dbm_to_mw(self.rx_floor_dbm)) & (
            power_mw >= self.noise_mw * db_to_linear(self.link_snr_db)
        )


class SinrReception(_LockingReception):
    """Every signal adds its power to every node's interference; capture applies.

    A frame is received iff its power is >= the rx floor (with SINR >= the preamble
    SNR at its start, when preamble detection is set), the receiver is free (not
    transmitting, not locked), and its minimum SINR over the frame, tracked as a
    piecewise-constant sum of powers, is >= the SINR threshold. A locked frame
    survives a weaker overlapping one. Carrier sense: busy while a signal at or
    above the CCA threshold is on the air.
    """

    def __init__(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> None:
        super().__init__(config, distances_m, streams)
        n = self.n
        th = self.thresholds
        self.rx_floor_mw = dbm_to_mw(th.rx_floor_dbm)
        self.not_self = ~np.eye(n, dtype=bool)
        self.interference = np.zeros(n)
        self.lock_sig = np.zeros(n)
        self.lock_min_sinr = np.zeros(n)
        self._on_air: dict[Frame, None] = {}

    def _links(
        self,
        config: ChannelConfig,
        distances_m: np.ndarray,
        streams: Sequence[np.random.Generator] | None,
    ) -> np.ndarray:
        # Called by Reception.__init__: power and thresholds decide who is in range.
        assert streams is not None  # sinr is never the default level
        n = distances_m.shape[0]
        phy = config.phy
        self._shadow = shadowing_db(phy, n, streams[2 * n])
        self.power_mw = rx_power_mw(phy, distances_m, self._shadow)
        self.power_mw.flags.writeable = False
        self.thresholds = SinrThresholds.from_phy(phy)
        self._fade_rngs = streams[n : 2 * n]
        self._fading = FADINGS[phy.fading](phy)
        return self.thresholds.in_range(self.power_mw)

    def update_row(self, a: int, distances_m: np.ndarray) -> np.ndarray:  # noqa: D102
        self.power_mw = _writable(self.power_mw)
        self.power_mw[a] = rx_power_mw(self.config.phy, distances_m, self._shadow, row=a)
        return self._set_row(a, self._row_in_range(a))

    def _row_in_range(self, a: int) -> np.ndarray:
        return self.thresholds.in_range(self.power_mw[a])

    def _weak_status(self, a: int, strong: np.ndarray) -> np.ndarray:
        """A frame of `a`'s status at its start, from where it is `strong` enough.

        OK where it is (and at `a`), else SENSITIVITY within range and RANGE beyond.
        """
        status = np.full(self.n, OK, dtype=np.int8)
        weak = ~strong & self.not_self[a]
        recv = self.in_range[a]
        status[weak & recv] = SENSITIVITY
        status[weak & ~recv] = RANGE
        return status

    def _start(self, a: int, frame: Frame) -> None:
        th = self.thresholds
        power = self._fading.apply(self.power_mw[a], self._fade_rngs[a])
        strong = power >= self.rx_floor_mw
        status = self._weak_status(a, strong)
        rest = strong
        if self.half_duplex:
            hd = strong & self._deaf(frame)
            status[hd] = HALF_DUPLEX
            rest = strong & ~hd
        busy = rest & self.locked
        status[busy] = COLLISION
        cand = rest & ~self.locked
        noise = th.noise_mw
        before = self.interference
        start_sinr = power / (noise + before)
        if th.preamble_snr is not None:
            failed = cand & (start_sinr < th.preamble_snr)
            status[failed] = SINR
            cand = cand & ~failed
        after = before + power
        self.interference = after
        # Receptions in progress see their SINR drop; keep the minimum over the frame.
        locked = self.locked
        if locked.any():
            sig = self.lock_sig
            sinr = sig / (noise + np.maximum(after - sig, 0.0))
            self.lock_min_sinr = np.where(
                locked, np.minimum(self.lock_min_sinr, sinr), self.lock_min_sinr
            )
        self.locked[cand] = True
        self.lock_ok[cand] = True
        self.lock_sig[cand] = power[cand]
        self.lock_min_sinr[cand] = start_sinr[cand]
        detect = power >= th.cca_mw
        detect[a] = True
        frame.status = status
        frame.lockable = cand
        frame.power = power
        frame.detect = detect
        self._on_air[frame] = None

    def _recompute_interference(self) -> None:
        """The sum of the powers still on the air, in their start order.

        Recomputed rather than subtracted, so that no drift builds up. Added one frame
        after the other: the same sums, bit for bit, as ``np.sum(..., axis=0)`` over
        them (a reduction over the outer axis adds row after row), without the copy
        into one array.
        """
        frames = iter(self._on_air)
        first = next(frames, None)
        if first is None:
            self.interference = np.zeros(self.n)
            return
        total = first.power.copy()
        for other in frames:
            total += other.power
        self.interference = total

    def end(self, frame: Frame) -> np.ndarray:
        """The frame ends: interference drops; receivers keep it if its SINR held."""
        del self._on_air[frame]
        self._sent(frame)
        self._recompute_interference()
        ok = self._settle(frame)
        low = ok & (self.lock_min_sinr < self.thresholds.sinr)
        frame.status[low] = SINR
        ok &= ~low
        self.locked[frame.lockable] = False
        return ok


def _writable(array: np.ndarray) -> np.ndarray:
    # A mobile medium rewrites rows of matrices that are read-only for a static one.
    return array if array.flags.writeable else array.copy()


RECEPTIONS: dict[str, type[Reception]] = {
    "ideal": IdealReception,
    "unit_disk": UnitDiskReception,
    "sinr": SinrReception,
}
"""Reception models by name."""

RECEPTION_MODELS: tuple[str, ...] = tuple(RECEPTIONS)
"""Names accepted by `ChannelConfig.reception`."""

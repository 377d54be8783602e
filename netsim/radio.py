"""What a node holds and what the medium counts: `Radio`, `Delivery`, `ChannelCounters`.

Also the receiver-side drop reasons (small integer codes, so that one frame's outcome at
every node is an ``int8`` vector and a message's drops are one `numpy.bincount`), the
size check every transmitter applies, and the `Meter` that keeps the counters and the
busy-time union.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    import simpy

__all__ = [
    "COLLISION",
    "HALF_DUPLEX",
    "LOSS",
    "N_REASONS",
    "OK",
    "RANGE",
    "SENSITIVITY",
    "SINR",
    "ChannelCounters",
    "Delivery",
    "Meter",
    "Radio",
    "Transmitter",
    "check_size",
    "make_deliveries",
]

# Receiver-side outcome of a frame, in the order the counters document them.
OK, RANGE, SENSITIVITY, HALF_DUPLEX, COLLISION, SINR, LOSS = range(7)
N_REASONS = 7


class Delivery(NamedTuple):
    """One frame as received by one node (immutable; a tuple, cheap to make per receiver).

    Attributes:
        sender: Id of the transmitting node.
        receiver: Id of the receiving node.
        payload: The sender's opaque payload, passed by reference (not copied).
        size_bytes: Message size as given to `Radio.send` (headers excluded).
        sent_s: Simulation time at which the transmission (of the first fragment)
            started.
        arrival_s: Time at which the end of the (last) frame reached this receiver:
            ``sent_s + airtime + distance / propagation_speed`` on the default level.
    """

    sender: int
    receiver: int
    payload: object
    size_bytes: int
    sent_s: float
    arrival_s: float


class Broadcast(NamedTuple):
    """One message as every receiver that got it got it: a `Delivery` per receiver, folded.

    `netsim.medium.Medium.collect_broadcasts` hands these out instead of filling the
    radios' inboxes (one record per message instead of one object per receiver).

    Attributes:
        sender: Id of the transmitting node.
        payload: The message.
        size_bytes: Its size.
        sent_s: When its first frame started.
        receivers: (R,) the nodes that received it, in the order their deliveries
            would have been made.
        arrivals_s: (R,) each receiver's `Delivery.arrival_s`.
    """

    sender: int
    payload: object
    size_bytes: int
    sent_s: float
    receivers: np.ndarray
    arrivals_s: np.ndarray


def make_deliveries(
    sender: int,
    receivers: list[int],
    payload: object,
    size_bytes: int,
    sent_s: float,
    arrivals_s: list[float],
) -> list[Delivery]:
    """Return one `Delivery` per receiver, paired with its arrival time.

    Uses ``tuple.__new__`` directly: this runs once per receiver of every message.
    """
    make = tuple.__new__
    return [
        make(Delivery, (sender, b, payload, size_bytes, sent_s, t))
        for b, t in zip(receivers, arrivals_s, strict=True)
    ]


def check_size(size_bytes: int) -> int:
    """Return `size_bytes` as an int.

    Raises:
        TypeError: If it is not an integer.
        ValueError: If it is negative.
    """
    size = operator.index(size_bytes)
    if size < 0:
        raise ValueError(f"size_bytes={size} must be >= 0")
    return size


@dataclass(slots=True)
class ChannelCounters:
    """Running totals of what the medium has done in this run.

    Receiver-side drops are counted once per (message, receiver other than the
    sender), with the first reason met, in this order: range, sensitivity,
    half-duplex, collision, SINR, loss. So for every message whose last frame went
    out, ``receptions + drops_range + drops_sensitivity + drops_half_duplex +
    drops_collision + drops_sinr + drops_loss == n_nodes - 1`` (receptions counted
    once delivered). Sender-side drops (`drops_superseded`, `drops_mac_give_up`)
    count messages.

    Attributes:
        transmissions: Messages that went on the air (first frame started).
        bytes_sent: Sum of on-air frame sizes, headers included.
        airtime_s: Sum of frame airtimes.
        receptions: Deliveries put into inboxes (counted when delivered).
        drops_range: Receivers out of range: beyond ``range_m`` (ideal, unit_disk),
            or whose mean received power fails the reception thresholds (sinr).
        drops_loss: Receivers that the loss model dropped.
        frames: Frames (fragments) sent; equals `transmissions` without fragmentation.
        drops_collision: Overlap with another signal (unit_disk), or the frame came
            while the receiver was locked onto another one (unit_disk, sinr).
        drops_half_duplex: The receiver was transmitting during the frame.
        drops_sensitivity: sinr: the mean power passes but this frame's (faded)
            power was below the sensitivity / preamble-detection power.
        drops_sinr: sinr: preamble detection failed on SINR, or the minimum SINR
            over the frame fell below the threshold.
        drops_mac_give_up: Messages dropped by 802.15.4 CSMA-CA after too many busy
            CCAs.
        drops_superseded: Messages replaced in the radio's one-message queue by a
            newer one before they started transmitting.
        topology_changes: Mobile nodes: link state changes (a pair coming into or going
            out of range) between consecutive samples of the link graph, taken every
            `netsim.medium.TOPOLOGY_SAMPLE_S` whatever the traffic (0 for static nodes).
    """

    transmissions: int = 0
    bytes_sent: int = 0
    airtime_s: float = 0.0
    receptions: int = 0
    drops_range: int = 0
    drops_loss: int = 0
    frames: int = 0
    drops_collision: int = 0
    drops_half_duplex: int = 0
    drops_sensitivity: int = 0
    drops_sinr: int = 0
    drops_mac_give_up: int = 0
    drops_superseded: int = 0
    topology_changes: int = 0


class Meter:
    """The `ChannelCounters` plus the union over time of all airtime intervals.

    Attributes:
        counters: The running counters.
    """

    __slots__ = ("_busy_closed_s", "_busy_end_s", "_busy_start_s", "counters")

    def __init__(self) -> None:
        self.counters = ChannelCounters()
        # Union of airtime, kept as a closed total plus one open interval.
        self._busy_closed_s = 0.0
        self._busy_start_s = 0.0
        self._busy_end_s = 0.0

    def frame(self, start_s: float, frame_bytes: int, airtime_s: float) -> None:
        """Count one frame of `frame_bytes` on the air from `start_s` for `airtime_s`."""
        counters = self.counters
        counters.frames += 1
        counters.bytes_sent += frame_bytes
        counters.airtime_s += airtime_s
        end_s = start_s + airtime_s
        # Frames start in non-decreasing time order, so the union is one open
        # interval plus a closed total.
        if start_s >= self._busy_end_s:
            self._busy_closed_s += self._busy_end_s - self._busy_start_s
            self._busy_start_s = start_s
            self._busy_end_s = end_s
        elif end_s > self._busy_end_s:
            self._busy_end_s = end_s

    def drops(self, counts: list[int]) -> None:
        """Add one message's outcomes: per reason code, how many nodes but its sender."""
        c = self.counters
        c.drops_range += counts[RANGE]
        c.drops_sensitivity += counts[SENSITIVITY]
        c.drops_half_duplex += counts[HALF_DUPLEX]
        c.drops_collision += counts[COLLISION]
        c.drops_sinr += counts[SINR]
        c.drops_loss += counts[LOSS]

    def counts(self, now_s: float) -> dict[str, float | int]:
        """Return the counters and ``busy_fraction`` at `now_s` as plain scalars."""
        c = self.counters
        now = float(now_s)
        busy = self._busy_closed_s
        if self._busy_end_s > self._busy_start_s:
            busy += max(0.0, min(now, self._busy_end_s) - self._busy_start_s)
        return {
            "transmissions": int(c.transmissions),
            "bytes_sent": int(c.bytes_sent),
            "airtime_s": float(c.airtime_s),
            "receptions": int(c.receptions),
            "drops_range": int(c.drops_range),
            "drops_loss": int(c.drops_loss),
            "frames": int(c.frames),
            "drops_collision": int(c.drops_collision),
            "drops_half_duplex": int(c.drops_half_duplex),
            "drops_sensitivity": int(c.drops_sensitivity),
            "drops_sinr": int(c.drops_sinr),
            "drops_mac_give_up": int(c.drops_mac_give_up),
            "drops_superseded": int(c.drops_superseded),
            "topology_changes": int(c.topology_changes),
            "busy_fraction": float(busy / now) if now > 0.0 else 0.0,
        }


class Transmitter(Protocol):
    """What a `Radio` hands its sends to (chosen once by the medium)."""

    def send(self, node: int, payload: object, size_bytes: int) -> None:
        """Take a message from `node`."""

    def send_each(self, sends: Sequence[tuple[int, object, int]]) -> None:
        """`send` for each (node, payload, size in bytes) in turn."""

    def when_idle(self, node: int) -> simpy.Event:
        """Return an event that fires once `node` has nothing queued or on the air."""


class Radio:
    """A node's interface to the medium: one way in, one way out.

    Obtain radios from `Medium.radio`; do not construct them directly. Deliveries
    wait in the radio until `take_arrived` drains them; `arrival` gives an event
    to wait on.

    Attributes:
        node: Id of the node that owns this radio.
    """

    __slots__ = ("_env", "_inbox", "_transmitter", "_waiter", "node")

    def __init__(self, env: simpy.Environment, node: int, transmitter: Transmitter) -> None:
        self._env = env
        self._transmitter = transmitter
        self.node = node
        self._inbox: list[Delivery] = []
        self._waiter: simpy.Event | None = None

    def send(self, payload: object, size_bytes: int) -> None:
        """Broadcast a message.

        On the default level the frame starts now. With a MAC or a collision model
        the message goes to the radio's one-message queue: if the previous message
        has not started transmitting yet (still in MAC access, or waiting), the new
        one replaces it (counted in ``drops_superseded``; a MAC backoff in progress
        carries on for the new message). A message larger than the frame limit is
        sent as fragments, back to back through the MAC.

        Args:
            payload: Opaque object handed unchanged to every receiver.
            size_bytes: Message size in bytes (a non-negative integer); with the
                configured ``header_bytes`` it sets the airtime.

        Raises:
            ValueError: If `size_bytes` is negative.
            TypeError: If `size_bytes` is not an integer.
        """
        self._transmitter.send(self.node, payload, size_bytes)

    def when_idle(self) -> simpy.Event:
        """Return an event that fires once this radio has nothing queued or on the air.

        Useful for saturated traffic: ``yield radio.when_idle()`` then send again.
        """
        return self._transmitter.when_idle(self.node)

    @property
    def inbox(self) -> tuple[Delivery, ...]:
        """The deliveries waiting to be taken, in arrival order (a snapshot)."""
        return tuple(self._inbox)

    def take_arrived(self) -> list[Delivery]:
        """Remove and return every delivery currently waiting.

        Returns:
            The deliveries sorted by ``(sender, sent_s)``, so that a node processing
            a batch does so in an order independent of event-queue tie-breaking.
        """
        items = self._inbox
        arrived = sorted(items, key=_sender_then_time)
        items.clear()
        return arrived

    def arrival(self) -> simpy.Event:
        """Return an event that succeeds once at least one delivery is waiting.

        Nothing is removed: drain with `take_arrived`. While an arrival event is
        pending, every call returns that same event. If a delivery is already
        waiting, the event returned has already been triggered.

        A delivery into an empty inbox succeeds the pending event one zero-delay
        event later (as a `simpy.Store` put followed by its get would), so a
        process waiting on it resumes at the same point of the event order.
        """
        waiter = self._waiter
        if waiter is None or waiter.triggered:
            waiter = self._waiter = self._env.event()
        if self._inbox and not waiter.triggered:
            waiter.succeed()
        return waiter

    def receive(self, delivery: Delivery) -> None:
        """Put `delivery` in this radio's inbox (called by the medium)."""
        inbox = self._inbox
        if not inbox:
            waiter = self._waiter
            if waiter is not None and not waiter.triggered:
                hop = self._env.event()
                hop.callbacks.append(self._wake)
                hop.succeed()
        inbox.append(delivery)

    def _wake(self, _hop: simpy.Event) -> None:
        # Whichever arrival event is pending now gets it, as a Store put hands its
        # item to whichever getter waits when the put is processed. The inbox may
        # have been drained, or the event succeeded by `arrival`, in the meantime.
        waiter = self._waiter
        if self._inbox and waiter is not None and not waiter.triggered:
            waiter.succeed()


#: A delivery's (sender, sent_s), read in C (`Delivery` is a tuple: fields 0 and 4).
_sender_then_time = operator.itemgetter(0, 4)

"""The two ways a message goes on the air, one chosen per medium.

- `DirectTransmitter` (default level: ideal reception, no MAC, no fragmentation): a
  frame starts at once and reaches each in-range receiver that the loss model keeps
  at ``now + (airtime + distance / c)``; one event per frame.
- `ContentionTransmitter` (every other level): a one-message queue per node, medium
  access through a `netsim.mac.Mac`, frames that occupy the channel and a
  `netsim.reception.Reception` model deciding each frame's outcome at every node.

Both count into a `netsim.radio.Meter` and hand finished deliveries to the medium's
``deliver`` callback through one timeout per message.
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numba
import numpy as np
import simpy
from simpy.core import NORMAL, URGENT

from netsim.mac import MACS, DcfPostBackoff
from netsim.radio import N_REASONS, Broadcast, check_size, make_deliveries
from netsim.reception import Frame

if TYPE_CHECKING:
    from netsim.config import ChannelConfig
    from netsim.loss import LossModel
    from netsim.radio import Meter
    from netsim.reception import Reception
    from netsim.topology import Topology
    from netsim.trace import Observer

__all__ = ["ContentionTransmitter", "DirectTransmitter"]

Deliver = Callable[[simpy.Event], None]


class DirectTransmitter:
    """Default level: no MAC, no collision, no half-duplex; sends never queue."""

    def __init__(
        self,
        env: simpy.Environment,
        config: ChannelConfig,
        topology: Topology,
        loss: LossModel,
        meter: Meter,
        deliver: Deliver,
        observer: Observer,
        before_frame: Callable[[int], None] | None = None,
    ) -> None:
        self.env = env
        self.config = config
        self._topology = topology
        self._loss = loss
        self._meter = meter
        self._deliver = deliver
        self._observer = observer
        self._before_frame = before_frame
        self._tx_end_s = [0.0] * topology.n_nodes
        #: When set (`netsim.medium.Medium.collect_broadcasts`): the list each frame
        #: appends ``(end_s, Broadcast)`` to, instead of scheduling its deliveries.
        self.bulk: list[tuple[float, Broadcast]] | None = None
        # Whole broadcasts on a static topology: per (sender, airtime), airtime + the
        # propagation delay to each neighbour, computed once.
        self._offsets: dict[tuple[int, float], np.ndarray] = {}

    def send(self, sender: int, payload: object, size_bytes: int) -> None:
        """Put one frame of `sender` on the air now."""
        size = check_size(size_bytes)
        if self.bulk is not None and self._before_frame is None:
            self._send_whole(((sender, payload, size),))
            return
        now = self.env.now
        if self._before_frame is not None:
            self._before_frame(sender)
        frame_size = size + self.config.header_bytes
        airtime = self.config.frame_airtime_s(frame_size)
        observer = self._observer
        index = observer.frame(sender, True, now, airtime, frame_size, payload)
        neighbours, receivers = self._on_air(sender, now, frame_size, airtime)
        observer.settled_direct(index, neighbours, receivers)
        if receivers.size == 0:
            observer.finished(index, None)
            return
        topology = self._topology

        # airtime + delay is summed first so that, for the farthest receiver,
        # arrival_s equals the event time SimPy computes (now + delay) bit for bit.
        delays_s = topology.distances_m[sender, receivers] / self.config.propagation_speed_mps
        # One event per frame, at the end of the frame at its farthest neighbour.
        # Nearer receivers get their frame in the same instant; their Delivery still
        # carries its own exact arrival_s (the gap is at most range_m / c).
        end_s = airtime + topology.max_delay_s[sender]
        if self.bulk is not None:
            arrivals_s = now + (airtime + delays_s)
            broadcast = Broadcast(sender, payload, size, now, receivers, arrivals_s)
            self.bulk.append((now + end_s, broadcast))
            return
        arrivals = (now + (airtime + delays_s)).tolist()
        deliveries = make_deliveries(sender, receivers.tolist(), payload, size, now, arrivals)
        frame_end = self.env.timeout(end_s, value=deliveries)
        frame_end.callbacks.append(self._deliver)
        observer.finished(index, frame_end)

    def _on_air(
        self, sender: int, now: float, frame_size: int, airtime: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Count a frame that starts now; return the neighbours and the receivers kept.

        The loss draw comes before any early return: a frame consumes its fixed-length
        draws even when the sender has no neighbour, so frame m of this sender always
        sees draw m.
        """
        counters = self._meter.counters
        counters.transmissions += 1
        self._meter.frame(now, frame_size, airtime)
        if now + airtime > self._tx_end_s[sender]:
            self._tx_end_s[sender] = now + airtime
        topology = self._topology
        counters.drops_range += topology.out_of_range[sender]
        neighbours = topology.neighbours[sender]
        receivers = self._loss.surviving(sender, neighbours, now, 8 * frame_size)
        counters.drops_loss += neighbours.size - receivers.size
        return neighbours, receivers

    def send_each(self, sends: Sequence[tuple[int, object, int]]) -> None:
        """`send` for each (sender, payload, size in bytes) in turn, all now."""
        if self.bulk is None or self._before_frame is not None:
            for sender, payload, size_bytes in sends:
                self.send(sender, payload, size_bytes)
            return
        self._send_whole([(sender, payload, check_size(size)) for sender, payload, size in sends])

    def _send_whole(self, sends: Sequence[tuple[int, object, int]]) -> None:
        """`send` of each (sender, payload, size) for a reader of whole broadcasts, untraced.

        On a static topology: the same counters, loss draws, arrivals and end time as
        `send` (the same expressions on the same values), without the observer's calls
        (no trace), with each frame size's airtime computed once per call and each
        neighbour's airtime plus delay once per sender and size.
        """
        now = self.env.now
        header = self.config.header_bytes
        airtimes: dict[int, float] = {}
        max_delay_s = self._topology.max_delay_s
        offsets_of = self._offsets
        bulk = self.bulk
        for sender, payload, size in sends:
            frame_size = size + header
            airtime = airtimes.get(frame_size)
            if airtime is None:
                airtime = airtimes[frame_size] = self.config.frame_airtime_s(frame_size)
            neighbours, receivers = self._on_air(sender, now, frame_size, airtime)
            if receivers.size == 0:
                continue
            offsets = offsets_of.get((sender, airtime))
            if offsets is None:
                distances_m = self._topology.distances_m[sender, neighbours]
                delays_s = distances_m / self.config.propagation_speed_mps
                offsets = offsets_of[(sender, airtime)] = airtime + delays_s
            if receivers is not neighbours:
                offsets = offsets[np.searchsorted(neighbours, receivers)]
            broadcast = Broadcast(sender, payload, size, now, receivers, now + offsets)
            bulk.append((now + (airtime + max_delay_s[sender]), broadcast))

    def when_idle(self, node: int) -> simpy.Event:
        """Return a timeout to the end of `node`'s last frame (now if none is on the air)."""
        return self.env.timeout(max(0.0, self._tx_end_s[node] - self.env.now))


class _Message:
    """A message in a radio's queue: its frames and, once on the air, its outcome."""

    __slots__ = ("frames", "next_frame", "ok", "payload", "reason", "sent_s", "size_bytes")

    def __init__(self, payload: object, size_bytes: int, frames: list[int]) -> None:
        self.payload = payload
        self.size_bytes = size_bytes
        self.frames = frames
        self.next_frame = 0  # index of the next frame to transmit; > 0 = started
        self.sent_s = 0.0
        self.ok: np.ndarray | None = None  # receivers that have every frame so far
        self.reason: np.ndarray | None = None  # first failure reason per receiver


class _Queue:
    """Per-radio queue state."""

    __slots__ = ("backlog", "head", "idle_waiters", "in_tx", "waiting")

    def __init__(self) -> None:
        self.head: _Message | None = None  # message being worked on
        self.waiting: _Message | None = None  # one-message queue behind a started head
        self.backlog: collections.deque[_Message] = collections.deque()  # queue fifo
        self.in_tx = False
        self.idle_waiters: list[simpy.Event] = []


class ContentionTransmitter:
    """Queue, MAC, frames on the air and message outcomes for the contention levels.

    Per-node state is held in numpy arrays (in the MAC and the reception model) so
    that a frame start or end updates every node with a handful of vector operations;
    Python loops run only over nodes with a MAC access in progress or over a
    message's actual receivers.

    Args:
        env: The SimPy environment.
        config: Channel parameters.
        topology: Positions, distances and neighbours.
        reception: The reception model.
        loss: The loss model.
        mac_rngs: One MAC stream per node.
        meter: Where frames and drops are counted.
        deliver: Callback of the timeout that carries a message's deliveries.
        observer: Told of every frame and its outcome (`netsim.trace`).
        before_frame: Called with the sender before each frame starts (mobile nodes:
            the medium brings the sender's links up to date), or None.
    """

    def __init__(
        self,
        env: simpy.Environment,
        config: ChannelConfig,
        topology: Topology,
        reception: Reception,
        loss: LossModel,
        mac_rngs: Sequence[np.random.Generator],
        meter: Meter,
        deliver: Deliver,
        observer: Observer,
        before_frame: Callable[[int], None] | None = None,
    ) -> None:
        n = topology.n_nodes
        self.env = env
        self.config = config
        self._before_frame = before_frame
        self._topology = topology
        self._reception = reception
        self._loss = loss
        self._meter = meter
        self._deliver = deliver
        self._observer = observer
        kind = config.mac.kind
        mac_class = DcfPostBackoff if kind == "csma" and config.mac.post_backoff else MACS[kind]
        self._mac = mac_class(
            env, config.mac, mac_rngs, self._start_frame, self._give_up
        )
        self._queues = [_Queue() for _ in range(n)]
        self._fifo = config.queue == "fifo"
        # Carrier sense turns busy this long after a frame starts (802.11: its CCA time).
        self._sense_delay = config.mac.sense_delay_s if config.mac.kind == "csma" else 0.0
        self._airtimes: dict[int, float] = {}  # frame bytes -> airtime
        self._receivers = np.zeros(n, dtype=np.int64)  # a message's, at its end
        self._arrivals = np.zeros(n)
        self._reasons = np.zeros(N_REASONS, dtype=np.int64)  # a message's outcome counts

    # Queue -----------------------------------------------------------------------

    def send_each(self, sends: Sequence[tuple[int, object, int]]) -> None:
        """`send` for each (node, payload, size in bytes) in turn."""
        for node, payload, size_bytes in sends:
            self.send(node, payload, size_bytes)

    def send(self, node: int, payload: object, size_bytes: int) -> None:
        """Queue a message of `node` (replacing one not yet on the air)."""
        size = check_size(size_bytes)
        message = _Message(payload, size, self.config.fragment_sizes(size))
        st = self._queues[node]
        counters = self._meter.counters
        if st.head is None:
            st.head = message
            self._mac.begin(node, True)
        elif self._fifo:
            st.backlog.append(message)
        elif st.head.next_frame == 0 and not st.in_tx:
            # Not on the air yet: the newer message replaces it; the MAC access
            # already under way (backoff, CCA) carries on for the new one.
            counters.drops_superseded += 1
            st.head = message
        else:
            if st.waiting is not None:
                counters.drops_superseded += 1
            st.waiting = message

    def when_idle(self, node: int) -> simpy.Event:
        """Return an event that fires once `node` has nothing queued or on the air."""
        st = self._queues[node]
        event = self.env.event()
        if st.head is None and not st.in_tx:
            event.succeed()
        else:
            st.idle_waiters.append(event)
        return event

    def _next_message(self, node: int) -> None:
        st = self._queues[node]
        if st.backlog:
            st.head = st.backlog.popleft()
        else:
            st.head = st.waiting
            st.waiting = None
        if st.head is not None:
            self._mac.begin(node, True)
        elif st.idle_waiters:
            waiters, st.idle_waiters = st.idle_waiters, []
            for event in waiters:
                event.succeed()

    def _give_up(self, node: int) -> None:
        self._meter.counters.drops_mac_give_up += 1
        self._next_message(node)

    # Frames ----------------------------------------------------------------------

    def _start_frame(self, a: int) -> None:
        env = self.env
        now = env.now
        st = self._queues[a]
        message = st.head
        assert message is not None
        size = message.frames[message.next_frame]
        first = message.next_frame == 0
        if first:
            message.sent_s = now
            self._meter.counters.transmissions += 1
        message.next_frame += 1
        st.in_tx = True
        if self._before_frame is not None:
            self._before_frame(a)
        airtime = self._airtimes.get(size)
        if airtime is None:
            airtime = self._airtimes[size] = self.config.frame_airtime_s(size)
        self._meter.frame(now, size, airtime)
        index = self._observer.frame(a, first, now, airtime, size, message.payload)

        frame = Frame(a, message, self._loss.kept(a, now, 8 * size))
        frame.index = index
        frame.start_s = now
        frame.end_s = now + airtime
        self._reception.start(frame)

        sense = env.timeout(self._sense_delay)
        sense.callbacks.append(lambda _event: self._sense_on(frame))
        end = simpy.Event(env)
        # Frame ends are URGENT: at any instant every ending frame is processed
        # before any frame starts or MAC decision is taken (intervals are half-open).
        end._ok = True
        end._value = None
        env.schedule(end, URGENT, airtime)
        end.callbacks.append(lambda _event: self._end_frame(frame))

    def _sense_on(self, frame: Frame) -> None:
        if frame.ended:
            return
        frame.sensed = True
        self._mac.sense_on(frame.detect)

    def _end_frame(self, frame: Frame) -> None:
        frame.ended = True
        a = frame.sender
        ok = self._reception.end(frame)
        status = frame.status
        self._loss.drop(frame.kept, ok, status)
        self._observer.settled(frame.index, ok, status)
        if frame.sensed:
            self._mac.sense_off(frame.detect)

        message: _Message = frame.message  # type: ignore[assignment]
        if message.ok is None:
            message.ok = ok
            message.reason = status
        else:
            assert message.reason is not None
            newly = message.ok & ~ok
            message.reason[newly] = status[newly]
            message.ok &= ok
        st = self._queues[a]
        st.in_tx = False
        self._mac.frame_ended(a, message.frames[message.next_frame - 1])
        if message.next_frame < len(message.frames):
            self._mac.begin(a, False)
            return
        self._finish_message(a, message, frame.index)
        self._next_message(a)

    def _finish_message(self, a: int, message: _Message, last: int) -> None:
        assert message.ok is not None and message.reason is not None
        env = self.env
        receivers, arrivals, reasons = self._receivers, self._arrivals, self._reasons
        count, longest = _arrivals(
            a, message.ok, message.reason, self._topology.distances_m[a],
            self.config.propagation_speed_mps, env.now, receivers, arrivals, reasons,
        )  # fmt: skip
        self._meter.drops(reasons.tolist())
        if count == 0:
            self._observer.finished(last, None)
            return
        deliveries = make_deliveries(
            a,
            receivers[:count].tolist(),
            message.payload,
            message.size_bytes,
            message.sent_s,
            arrivals[:count].tolist(),
        )
        # A timeout of the longest delay carrying the deliveries (`env.timeout`'s steps).
        done = simpy.Event(env)
        done._ok = True
        done._value = deliveries
        done.callbacks.append(self._deliver)
        env.schedule(done, NORMAL, longest)
        self._observer.finished(last, done)


@numba.njit(cache=True, nogil=True)
def _arrivals(a, ok, reason, distances_m, speed_mps, now, receivers, arrivals, reasons):
    """A message of `a` has ended: who has it, when, and why the others do not.

    Fills the buffers: the receivers in `ok`, ascending, and when the message reaches
    each; per reason code, how many nodes but `a` ended with it.

    Returns:
        How many receivers, and the longest delay (``distance / speed`` each, the
        arrival ``now + delay``).
    """
    reasons[:] = 0
    for b in range(reason.shape[0]):
        if b != a:
            reasons[reason[b]] += 1
    count = 0
    longest = 0.0
    for b in range(ok.shape[0]):
        if ok[b]:
            delay = distances_m[b] / speed_mps
            receivers[count] = b
            arrivals[count] = delay + now
            if count == 0 or delay > longest:
                longest = delay
            count += 1
    return count, longest

"""Shared broadcast medium over a static unit-disk network, on SimPy.

The medium knows only positions, sizes and opaque payloads (as ns-3's channel does);
it never looks inside a payload. Each node owns one `Radio` with one way in
(`Radio.send`) and one way out (`Radio.inbox`, a `simpy.Store` of `Delivery`).

Levels (one code path each way, chosen by `ChannelConfig`):

- Default level (``reception="ideal"``, ``mac.kind="none"``, no fragmentation): a frame
  of ``size_bytes`` sent at ``t`` by node ``a`` ends at receiver ``b`` at
  ``t + airtime + d(a, b) / c``. No MAC, no collision, no half-duplex; sends never
  queue. This path, and its random draws, are exactly those of the first netsim.
- Contention levels (anything else): each radio has a MAC and a one-message queue,
  frames occupy the channel, and receivers apply the configured reception model
  (``ideal``, ``unit_disk`` or ``sinr``); see `Medium` for the exact semantics.

Randomness and common random numbers: at construction the medium spawns
``n_nodes + 1`` child generators from the `rng` it is given (one call to
``rng.spawn``): child ``a < n_nodes`` belongs to sender ``a``; the last child draws
the initial Gilbert-Elliott link states. For every frame, sender ``a`` draws a
fixed-length vector of ``n_nodes`` uniforms indexed by receiver id for the loss
decision and, for Gilbert-Elliott only, a second such vector for the state
transition, whether or not those receivers are in range. So the m-th frame of
sender ``a`` sees the same draws whatever any other node did, and two protocols that
send different numbers of frames face identical channel luck on the frames they
share.

Contention levels then make one more ``rng.spawn(2 * n_nodes + 1)`` call, after the
first: child ``a`` is node ``a``'s MAC stream (jitter, backoff), child ``n_nodes + a``
its fading stream (one vector of ``n_nodes`` gains per frame it sends), and the last
child draws the shadowing matrix. The default level makes no second call, so it
leaves `rng`'s spawn counter exactly as before.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numpy as np
import simpy
from simpy.core import URGENT

from netsim.config import ChannelConfig
from netsim.phy import db_to_linear, dbm_to_mw, mean_rx_power_mw

__all__ = ["ChannelCounters", "Delivery", "Medium", "Radio"]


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


# Reason codes for receiver-side outcomes (index into a bincount).
_OK, _RANGE, _SENSITIVITY, _HALF_DUPLEX, _COLLISION, _SINR, _LOSS = range(7)
_REASON_FIELDS = (
    (_RANGE, "drops_range"),
    (_SENSITIVITY, "drops_sensitivity"),
    (_HALF_DUPLEX, "drops_half_duplex"),
    (_COLLISION, "drops_collision"),
    (_SINR, "drops_sinr"),
    (_LOSS, "drops_loss"),
)


class Radio:
    """A node's interface to the medium: one way in, one way out.

    Obtain radios from `Medium.radio`; do not construct them directly.

    Attributes:
        node: Id of the node that owns this radio.
        inbox: `simpy.Store` into which the medium puts each `Delivery` addressed
            to this node. A process may ``yield radio.inbox.get()`` to wait for the
            next frame, or call `take_arrived` to drain everything at once.
    """

    __slots__ = ("_medium", "inbox", "node")

    def __init__(self, medium: Medium, node: int, inbox: simpy.Store) -> None:
        self._medium = medium
        self.node = node
        self.inbox = inbox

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
        medium = self._medium
        if medium._engine is None:
            medium._transmit(self.node, payload, size_bytes)
        else:
            medium._engine.send(self.node, payload, size_bytes)

    def when_idle(self) -> simpy.Event:
        """Return an event that fires once this radio has nothing queued or on the air.

        Useful for saturated traffic: ``yield radio.when_idle()`` then send again.
        """
        medium = self._medium
        if medium._engine is None:
            return medium.env.timeout(max(0.0, medium._tx_end_s[self.node] - medium.env.now))
        return medium._engine.when_idle(self.node)

    def take_arrived(self) -> list[Delivery]:
        """Remove and return every delivery currently waiting in the inbox.

        Returns:
            The deliveries sorted by ``(sender, sent_s)``, so that a node processing
            a batch does so in an order independent of event-queue tie-breaking.
        """
        items = self.inbox.items
        arrived = sorted(items, key=_sender_then_time)
        items.clear()
        return arrived


def _sender_then_time(delivery: Delivery) -> tuple[int, float]:
    return delivery.sender, delivery.sent_s


class Medium:
    """Static broadcast channel: unit disk or SINR, with MAC, collisions and loss.

    Contention semantics (every level but the default one):

    - Intervals: a frame occupies ``[start, start + airtime)`` on the sender's clock
      at every node; overlap and carrier sense ignore propagation delay (an error of
      at most range / c, 0.17 us at 51 m, far below a 9 us slot). Deliveries still
      carry each receiver's own ``arrival_s = frame end + distance / c``.
    - A node senses a new transmission from its start instant, but only after every
      decision already due at that instant, so two backoffs that end in the same
      slot both transmit (and collide), as in ns-3.
    - ``unit_disk`` (INET): a frame is receivable within ``range_m``, interferes
      within the interference range, is sensed within the detection range. A
      receiver locks onto the first receivable signal that finds it free (not
      transmitting, no interfering signal on the air); any later overlapping
      interfering signal destroys the locked frame and is itself lost (collision).
    - ``sinr``: every signal adds its power to every node's interference (energy
      below sensitivity interferes too). A frame is received iff its power is
      >= sensitivity (and >= preamble_detection_dbm, with SINR >= the preamble SNR at
      its start, when set), the receiver is free (not transmitting, not locked), and
      its minimum SINR over the frame, tracked as a piecewise-constant sum of
      powers, is >= sinr_threshold_db. Capture follows: a locked frame survives a
      weaker overlapping one. Carrier sense: busy while a signal at or above
      cca_threshold_dbm is on the air.
    - ``ideal`` with a MAC: no collisions; the MAC senses within the detection range.
    - Half-duplex (``unit_disk``, ``sinr``): a transmitting node receives nothing; a
      node that starts to transmit loses the frame it was receiving.
    - The loss model applies last, to frames that survived everything else.

    Args:
        env: The SimPy environment that times the frames.
        config: Channel parameters.
        positions_m: Array of shape ``(n_nodes, 2)``: node positions in metres,
            fixed for the run.
        rng: Source of all randomness; the medium spawns its own child streams from
            it (see the module docstring) and never draws from `rng` itself.

    Attributes:
        env: The SimPy environment.
        config: The channel configuration.
        n_nodes: Number of nodes.
        counters: Running `ChannelCounters`; `counts` gives them as a plain dict.

    Raises:
        ValueError: If `positions_m` is not a finite ``(n, 2)`` array with n >= 1.
        TypeError: If `rng` is not a `numpy.random.Generator`.
    """

    def __init__(
        self,
        env: simpy.Environment,
        config: ChannelConfig,
        positions_m: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        positions = np.array(positions_m, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 2 or positions.shape[0] < 1:
            raise ValueError(
                f"positions_m must have shape (n_nodes, 2) with n_nodes >= 1, got {positions.shape}"
            )
        if not np.all(np.isfinite(positions)):
            raise ValueError("positions_m must be finite")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        positions.flags.writeable = False

        self.env = env
        self.config = config
        self.n_nodes = int(positions.shape[0])
        self.counters = ChannelCounters()
        self._positions_m = positions

        n = self.n_nodes
        # One spawn call, children in a fixed order: per-sender streams first, the
        # link-state stream last, so adding a stream later means appending it.
        children = rng.spawn(n + 1)
        self._sender_rngs = children[:n]
        state_rng = children[n]

        # sqrt(dx*dx + dy*dy) rather than hypot: it is exactly reproducible by a
        # plain-Python check, so "in range iff distance <= range_m" is testable bit
        # for bit at the boundary.
        delta = positions[:, None, :] - positions[None, :, :]
        distances = np.sqrt(delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1])
        distances.flags.writeable = False
        self._distances_m = distances

        self._power_mw: np.ndarray | None = None
        if config.reception == "sinr":
            # The shadowing stream is child 2n of the contention spawn (see the module
            # docstring); spawn it here once and hand the list to the engine below.
            phy = config.phy
            self._extra_rngs = rng.spawn(2 * n + 1)
            self._power_mw = mean_rx_power_mw(phy, distances, self._extra_rngs[2 * n])
            noise_mw = dbm_to_mw(phy.noise_dbm())
            rx_floor_dbm = phy.sensitivity_dbm
            snr_need_db = phy.sinr_threshold_db
            if phy.preamble_detection_dbm is not None:
                rx_floor_dbm = max(rx_floor_dbm, phy.preamble_detection_dbm)
                snr_need_db = max(snr_need_db, phy.preamble_detection_snr_db)
            # Neighbours at the sinr level: the mean power (no fading, no
            # interference) passes every reception threshold.
            in_range = (self._power_mw >= dbm_to_mw(rx_floor_dbm)) & (
                self._power_mw >= noise_mw * db_to_linear(snr_need_db)
            )
        else:
            in_range = distances <= config.range_m
        np.fill_diagonal(in_range, False)
        self._in_range = in_range
        self._neighbours = tuple(_read_only(np.flatnonzero(row)) for row in in_range)
        degree = in_range.sum(axis=1)
        self._out_of_range = [int(n - 1 - k) for k in degree]
        speed = config.propagation_speed_mps
        self._max_delay_s = [
            float(distances[a, nbrs].max()) / speed if nbrs.size else 0.0
            for a, nbrs in enumerate(self._neighbours)
        ]

        loss = config.loss
        self._loss_model = loss.model
        self._link_bad: np.ndarray | None = None
        if loss.model == "gilbert_elliott":
            # Start every directed link in the stationary distribution so the loss
            # rate has no warm-up transient.
            self._link_bad = state_rng.random((n, n)) < loss.stationary_bad()

        self._radios: list[Radio | None] = [None] * n
        self._tx_end_s = [0.0] * n
        # Union of airtime over time, kept as closed total + one open interval.
        self._busy_closed_s = 0.0
        self._busy_start_s = 0.0
        self._busy_end_s = 0.0
        self._engine: _Contention | None = None
        if not config.is_default_level():
            extra = self._extra_rngs if self._power_mw is not None else rng.spawn(2 * n + 1)
            self._engine = _Contention(self, extra)

    # Topology -------------------------------------------------------------------

    @property
    def positions_m(self) -> np.ndarray:
        """Read-only ``(n_nodes, 2)`` array of node positions."""
        return self._positions_m

    @property
    def distances_m(self) -> np.ndarray:
        """Read-only ``(n_nodes, n_nodes)`` matrix of pairwise distances."""
        return self._distances_m

    def neighbours(self, node: int) -> np.ndarray:
        """Return the nodes that hear `node`.

        Args:
            node: Node id.

        Returns:
            Read-only, ascending integer array of the nodes at distance
            ``<= range_m`` from `node`, excluding `node` itself.
        """
        return self._neighbours[self._check_node(node)]

    def graph(self) -> nx.Graph:
        """Return the unit-disk connectivity graph.

        Returns:
            A new undirected `networkx.Graph` with nodes ``0..n_nodes-1`` (attribute
            ``pos``: ``(x, y)`` in metres) and an edge, with attribute
            ``distance_m``, between every pair within ``range_m``.
        """
        g = nx.Graph()
        g.add_nodes_from(
            (i, {"pos": (float(x), float(y))}) for i, (x, y) in enumerate(self._positions_m)
        )
        rows, cols = np.nonzero(np.triu(self._in_range, k=1))
        g.add_edges_from(
            (int(a), int(b), {"distance_m": float(self._distances_m[a, b])})
            for a, b in zip(rows, cols, strict=True)
        )
        return g

    # Radios and timing ----------------------------------------------------------

    def radio(self, node: int) -> Radio:
        """Return the radio of `node`, creating it on first use.

        Args:
            node: Node id in ``0..n_nodes-1``.

        Returns:
            The same `Radio` object on every call for a given node.
        """
        node = self._check_node(node)
        radio = self._radios[node]
        if radio is None:
            radio = Radio(self, node, simpy.Store(self.env))
            self._radios[node] = radio
        return radio

    def airtime_s(self, size_bytes: int) -> float:
        """Return the on-air time of a message of `size_bytes` (MAC waits excluded).

        The sum over its frames of ``preamble_s + 8 * (bytes + header_bytes) /
        bitrate_bps`` (rounded to whole symbols when ``symbol_s`` > 0). With the
        default config this is ``preamble_s + 8 * size_bytes / bitrate_bps``.

        Args:
            size_bytes: Message size in bytes.

        Returns:
            Airtime in seconds.
        """
        config = self.config
        sizes = config.fragment_sizes(size_bytes)
        if len(sizes) == 1:
            return config.frame_airtime_s(sizes[0])
        return math.fsum(config.frame_airtime_s(size) for size in sizes)

    def counts(self) -> dict[str, float | int]:
        """Return the counters as a dict of plain Python scalars.

        Returns:
            The `ChannelCounters` fields, plus ``busy_fraction``: the fraction of
            elapsed simulated time during which at least one frame was on the air
            anywhere (the union over time of all airtime intervals, sender clock,
            divided by ``env.now``; 0 at time 0).
        """
        c = self.counters
        now = float(self.env.now)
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
            "busy_fraction": float(busy / now) if now > 0.0 else 0.0,
        }

    def _note_airtime(self, start_s: float, end_s: float) -> None:
        # Frames start in non-decreasing time order, so the union is one open
        # interval plus a closed total.
        if start_s >= self._busy_end_s:
            self._busy_closed_s += self._busy_end_s - self._busy_start_s
            self._busy_start_s = start_s
            self._busy_end_s = end_s
        elif end_s > self._busy_end_s:
            self._busy_end_s = end_s

    # Internals ------------------------------------------------------------------

    def _check_node(self, node: int) -> int:
        node = operator.index(node)
        if not 0 <= node < self.n_nodes:
            raise ValueError(f"node={node} is outside the allowed range [0, {self.n_nodes - 1}]")
        return node

    def _transmit(self, sender: int, payload: object, size_bytes: int) -> None:
        size = operator.index(size_bytes)
        if size < 0:
            raise ValueError(f"size_bytes={size} must be >= 0")
        now = self.env.now
        frame_size = size + self.config.header_bytes
        airtime = self.config.frame_airtime_s(frame_size)
        counters = self.counters
        counters.transmissions += 1
        counters.frames += 1
        counters.bytes_sent += frame_size
        counters.airtime_s += airtime
        self._note_airtime(now, now + airtime)
        if now + airtime > self._tx_end_s[sender]:
            self._tx_end_s[sender] = now + airtime
        counters.drops_range += self._out_of_range[sender]

        # Drawn before the early return below: a frame consumes its fixed-length
        # draws even when the sender has no neighbour, so frame m of this sender
        # always sees draw m.
        receivers = self._surviving_receivers(sender)
        counters.drops_loss += self._neighbours[sender].size - receivers.size
        if receivers.size == 0:
            return

        # airtime + delay is summed first so that, for the farthest receiver,
        # arrival_s equals the event time SimPy computes (now + delay) bit for bit.
        delays_s = self._distances_m[sender, receivers] / self.config.propagation_speed_mps
        # Element-wise float64 sums, the same as per element in Python; lists and
        # tuple.__new__ because this runs once per receiver of every frame.
        arrivals = (now + (airtime + delays_s)).tolist()
        make = tuple.__new__
        deliveries = [
            make(Delivery, (sender, b, payload, size, now, t))
            for b, t in zip(receivers.tolist(), arrivals, strict=True)
        ]
        # One event per frame, at the end of the frame at its farthest neighbour.
        # Nearer receivers get their frame in the same instant; their Delivery still
        # carries its own exact arrival_s (the gap is at most range_m / c).
        frame_end = self.env.timeout(airtime + self._max_delay_s[sender], value=deliveries)
        frame_end.callbacks.append(self._deliver)

    def _surviving_receivers(self, sender: int) -> np.ndarray:
        """Draw this frame's loss outcomes and return the receivers that keep it."""
        neighbours = self._neighbours[sender]
        model = self._loss_model
        if model == "none":
            return neighbours
        loss = self.config.loss
        rng = self._sender_rngs[sender]
        n = self.n_nodes
        if model == "bernoulli":
            u_loss = rng.random(n)
            return neighbours[u_loss[neighbours] >= loss.p]

        # Gilbert-Elliott. Order per packet on a link: decide loss with the current
        # state, then step the state. Only links this frame actually crosses (the
        # in-range ones) advance, so a link's chain is indexed by its own packets.
        u_loss = rng.random(n)
        u_step = rng.random(n)
        link_bad = self._link_bad
        assert link_bad is not None  # set in __init__ for this model
        bad = link_bad[sender, neighbours]
        loss_p = np.where(bad, loss.loss_bad, loss.loss_good)
        kept = u_loss[neighbours] >= loss_p
        u = u_step[neighbours]
        stays_or_turns_bad = np.where(bad, u >= loss.p_bad_to_good, u < loss.p_good_to_bad)
        link_bad[sender, neighbours] = stays_or_turns_bad
        return neighbours[kept]

    def _deliver(self, event: simpy.Event) -> None:
        deliveries: list[Delivery] = event.value
        radios = self._radios
        for delivery in deliveries:
            radio = radios[delivery.receiver] or self.radio(delivery.receiver)
            inbox = radio.inbox
            if inbox.get_queue:
                inbox.put(delivery)
            else:
                # Nobody waits on this unbounded store: a put event would only append.
                inbox.items.append(delivery)
        self.counters.receptions += len(deliveries)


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


class _Frame:
    """One frame on the air."""

    __slots__ = (
        "detect",
        "ended",
        "fid",
        "intf",
        "kept",
        "lockable",
        "message",
        "power",
        "sender",
        "sensed",
        "status",
    )


class _MacState:
    """Per-radio MAC and queue state."""

    __slots__ = (
        "access_start",
        "backoff_left",
        "be",
        "gen",
        "head",
        "idle_waiters",
        "in_tx",
        "nb",
        "waiting",
    )

    def __init__(self) -> None:
        self.head: _Message | None = None  # message being worked on
        self.waiting: _Message | None = None  # one-message queue behind a started head
        self.in_tx = False
        self.gen = 0  # invalidates stale MAC timers
        self.backoff_left = 0
        self.access_start = 0.0
        self.nb = 0
        self.be = 0
        self.idle_waiters: list[simpy.Event] = []


class _Contention:
    """Event-driven MAC, carrier sense and reception for the contention levels.

    Per-node state is held in numpy arrays so that a frame start or end updates every
    node with a handful of vector operations; Python loops run only over nodes with a
    MAC access in progress or over a message's actual receivers.
    """

    def __init__(self, medium: Medium, extra_rngs: list[np.random.Generator]) -> None:
        self.medium = medium
        self.env = medium.env
        cfg = medium.config
        self.cfg = cfg
        n = medium.n_nodes
        self.n = n
        self.mac_rngs = extra_rngs[:n]
        self.fade_rngs = extra_rngs[n : 2 * n]
        self.level = cfg.reception
        self.half_duplex = cfg.half_duplex
        self.mac = cfg.mac
        dist = medium._distances_m
        self.recv_mask = medium._in_range
        if self.level == "sinr":
            phy = cfg.phy
            self.power_mw = medium._power_mw
            self.noise_mw = dbm_to_mw(phy.noise_dbm())
            floor_dbm = phy.sensitivity_dbm
            if phy.preamble_detection_dbm is not None:
                floor_dbm = max(floor_dbm, phy.preamble_detection_dbm)
            self.rx_floor_mw = dbm_to_mw(floor_dbm)
            self.pd_snr = (
                db_to_linear(phy.preamble_detection_snr_db)
                if phy.preamble_detection_dbm is not None
                else None
            )
            self.sinr_thr = db_to_linear(phy.sinr_threshold_db)
            self.cca_mw = dbm_to_mw(phy.cca_threshold_dbm)
            self.fading = phy.fading
            self.nakagami_m = phy.nakagami_m
            self.interference = np.zeros(n)
        else:
            self.intf_mask = dist <= cfg.effective_interference_range_m
            np.fill_diagonal(self.intf_mask, False)
            self.det_mask = dist <= cfg.effective_detection_range_m
            np.fill_diagonal(self.det_mask, True)
            self.n_intf = np.zeros(n, dtype=np.int32)
        self.transmitting = np.zeros(n, dtype=bool)
        self.locked = np.zeros(n, dtype=bool)
        self.lock_ok = np.zeros(n, dtype=bool)
        self.lock_reason = np.zeros(n, dtype=np.int8)
        self.lock_sig = np.zeros(n)
        self.lock_min_sinr = np.zeros(n)
        self.n_sensed = np.zeros(n, dtype=np.int32)
        self.idle_since = np.zeros(n)
        self.dcf_counting = np.zeros(n, dtype=bool)
        self.dcf_waiting = np.zeros(n, dtype=bool)  # DCF access frozen, waits for idle
        self.in_cca = np.zeros(n, dtype=bool)
        self.cca_busy = np.zeros(n, dtype=bool)
        self.states = [_MacState() for _ in range(n)]
        self.active: dict[int, _Frame] = {}
        self.next_fid = 0
        self.not_self = ~np.eye(n, dtype=bool)

    # Queue -----------------------------------------------------------------------

    def send(self, node: int, payload: object, size_bytes: int) -> None:
        size = operator.index(size_bytes)
        if size < 0:
            raise ValueError(f"size_bytes={size} must be >= 0")
        message = _Message(payload, size, self.cfg.fragment_sizes(size))
        st = self.states[node]
        counters = self.medium.counters
        if st.head is None:
            st.head = message
            self._begin_access(node)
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
        st = self.states[node]
        event = self.env.event()
        if st.head is None and not st.in_tx:
            event.succeed()
        else:
            st.idle_waiters.append(event)
        return event

    def _next_message(self, node: int) -> None:
        st = self.states[node]
        st.head = st.waiting
        st.waiting = None
        if st.head is not None:
            self._begin_access(node)
        elif st.idle_waiters:
            waiters, st.idle_waiters = st.idle_waiters, []
            for event in waiters:
                event.succeed()

    # MAC -------------------------------------------------------------------------

    def _after(self, delay_s: float, callback, node: int) -> None:
        st = self.states[node]
        st.gen += 1
        gen = st.gen
        event = self.env.timeout(delay_s)
        event.callbacks.append(lambda _event: callback(node, gen))

    def _begin_access(self, node: int) -> None:
        """Start medium access for the head message's next frame."""
        kind = self.mac.kind
        st = self.states[node]
        assert st.head is not None
        if kind == "none":
            # A zero-delay timer, so a frame never starts inside another frame's end
            # handler (all ends at an instant are processed before any start).
            self._after(0.0, self._access_done, node)
        elif kind == "jitter":
            delay = 0.0
            if st.head.next_frame == 0:
                delay = float(self.mac_rngs[node].random()) * self.mac.jitter_s
            self._after(delay, self._access_done, node)
        elif kind == "csma":
            st.backoff_left = int(self.mac_rngs[node].integers(0, self.mac.cw_min + 1))
            if self.n_sensed[node] == 0:
                now = self.env.now
                self._dcf_count(node, max(now, self.idle_since[node] + self.mac.difs_s))
            else:
                self.dcf_waiting[node] = True
        else:
            st.nb = 0
            st.be = self.mac.min_be
            self._csma154_delay(node)

    def _access_done(self, node: int, gen: int) -> None:
        if self.states[node].gen == gen:
            self._start_frame(node)

    def _dcf_count(self, node: int, start_s: float) -> None:
        """802.11 DCF: count the remaining backoff slots from `start_s` (idle)."""
        st = self.states[node]
        st.access_start = start_s
        self.dcf_counting[node] = True
        self.dcf_waiting[node] = False
        self._after(start_s + st.backoff_left * self.mac.slot_s - self.env.now, self._dcf_done, node)

    def _dcf_done(self, node: int, gen: int) -> None:
        if self.states[node].gen == gen:
            self.dcf_counting[node] = False
            self._start_frame(node)

    def _dcf_freeze(self, nodes: np.ndarray) -> None:
        now = self.env.now
        slot = self.mac.slot_s
        for b in nodes.tolist():
            st = self.states[b]
            if now > st.access_start:
                # Slots that ended idle (a boundary exactly at `now` counts: the
                # busy signal is sensed after decisions due at this instant).
                elapsed = math.floor((now - st.access_start) / slot + 1e-6)
                st.backoff_left = max(st.backoff_left - elapsed, 0)
            st.gen += 1
            self.dcf_counting[b] = False
            self.dcf_waiting[b] = True

    def _csma154_delay(self, node: int) -> None:
        st = self.states[node]
        periods = int(self.mac_rngs[node].integers(0, 1 << st.be))
        self._after(periods * self.mac.backoff_unit_s, self._csma154_cca, node)

    def _csma154_cca(self, node: int, gen: int) -> None:
        if self.states[node].gen != gen:
            return
        self.in_cca[node] = True
        self.cca_busy[node] = self.n_sensed[node] > 0
        self._after(self.mac.cca_s, self._csma154_cca_end, node)

    def _csma154_cca_end(self, node: int, gen: int) -> None:
        st = self.states[node]
        if st.gen != gen:
            return
        self.in_cca[node] = False
        if not self.cca_busy[node]:
            self._after(self.mac.turnaround_s, self._access_done, node)
            return
        st.nb += 1
        st.be = min(st.be + 1, self.mac.max_be)
        if st.nb > self.mac.max_backoffs:
            # IEEE 802.15.4 unslotted CSMA-CA: NB > macMaxCSMABackoffs -> failure.
            self.medium.counters.drops_mac_give_up += 1
            self._next_message(node)
        else:
            self._csma154_delay(node)

    # Frames ----------------------------------------------------------------------

    def _start_frame(self, a: int) -> None:
        medium = self.medium
        env = self.env
        now = env.now
        st = self.states[a]
        message = st.head
        assert message is not None
        size = message.frames[message.next_frame]
        if message.next_frame == 0:
            message.sent_s = now
            medium.counters.transmissions += 1
        message.next_frame += 1
        st.in_tx = True
        airtime = self.cfg.frame_airtime_s(size)
        counters = medium.counters
        counters.frames += 1
        counters.bytes_sent += size
        counters.airtime_s += airtime
        medium._note_airtime(now, now + airtime)

        frame = _Frame()
        frame.fid = self.next_fid
        self.next_fid += 1
        frame.sender = a
        frame.message = message
        frame.sensed = False
        frame.ended = False
        frame.kept = self._loss_kept(a)

        if self.half_duplex and self.locked[a] and self.lock_ok[a]:
            self.lock_ok[a] = False
            self.lock_reason[a] = _HALF_DUPLEX
        if self.level == "sinr":
            self._start_sinr(a, frame)
        elif self.level == "unit_disk":
            self._start_unit_disk(a, frame)
        else:
            status = np.where(self.recv_mask[a], _OK, _RANGE).astype(np.int8)
            frame.status = status
            frame.lockable = self.recv_mask[a]
            frame.detect = self.det_mask[a]
        self.transmitting[a] = True
        self.active[frame.fid] = frame

        sense = env.timeout(0.0)
        sense.callbacks.append(lambda _event: self._sense_on(frame))
        end = simpy.Event(env)
        # Frame ends are URGENT: at any instant every ending frame is processed
        # before any frame starts or MAC decision is taken (intervals are half-open).
        end._ok = True
        end._value = None
        env.schedule(end, URGENT, airtime)
        end.callbacks.append(lambda _event: self._end_frame(frame))

    def _start_unit_disk(self, a: int, frame: _Frame) -> None:
        recv = self.recv_mask[a]
        intf = self.intf_mask[a]
        status = np.where(recv, _OK, _RANGE).astype(np.int8)
        status[a] = _OK
        rest = recv
        if self.half_duplex:
            hd = recv & self.transmitting
            status[hd] = _HALF_DUPLEX
            rest = recv & ~hd
        busy = rest & (self.n_intf > 0)
        status[busy] = _COLLISION
        # This signal destroys every reception it reaches (INET: no capture).
        hit = intf & self.locked & self.lock_ok
        self.lock_ok[hit] = False
        self.lock_reason[hit] = _COLLISION
        lockable = rest & ~busy
        self.locked[lockable] = True
        self.lock_ok[lockable] = True
        self.n_intf[intf] += 1
        frame.status = status
        frame.lockable = lockable
        frame.intf = intf
        frame.detect = self.det_mask[a]

    def _start_sinr(self, a: int, frame: _Frame) -> None:
        power = self.power_mw[a]
        if self.fading == "rayleigh":
            power = power * self.fade_rngs[a].standard_exponential(self.n)
        elif self.fading == "nakagami":
            m = self.nakagami_m
            power = power * self.fade_rngs[a].gamma(m, 1.0 / m, self.n)
        strong = power >= self.rx_floor_mw
        status = np.full(self.n, _OK, dtype=np.int8)
        weak = ~strong & self.not_self[a]
        status[weak & self.recv_mask[a]] = _SENSITIVITY
        status[weak & ~self.recv_mask[a]] = _RANGE
        rest = strong
        if self.half_duplex:
            hd = strong & self.transmitting
            status[hd] = _HALF_DUPLEX
            rest = strong & ~hd
        busy = rest & self.locked
        status[busy] = _COLLISION
        cand = rest & ~self.locked
        noise = self.noise_mw
        before = self.interference
        start_sinr = power / (noise + before)
        if self.pd_snr is not None:
            failed = cand & (start_sinr < self.pd_snr)
            status[failed] = _SINR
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
        detect = power >= self.cca_mw
        detect[a] = True
        frame.status = status
        frame.lockable = cand
        frame.power = power
        frame.detect = detect

    def _sense_on(self, frame: _Frame) -> None:
        if frame.ended:
            return
        frame.sensed = True
        detect = frame.detect
        newly_busy = detect & (self.n_sensed == 0)
        self.n_sensed[detect] += 1
        if self.mac.kind == "csma":
            freeze = newly_busy & self.dcf_counting
            if freeze.any():
                self._dcf_freeze(np.flatnonzero(freeze))
        elif self.mac.kind == "csma_802154":
            self.cca_busy |= detect & self.in_cca

    def _end_frame(self, frame: _Frame) -> None:
        frame.ended = True
        a = frame.sender
        del self.active[frame.fid]
        self.transmitting[a] = False
        status = frame.status
        mine = frame.lockable
        if self.level == "ideal":
            ok = mine.copy()
        else:
            if self.level == "unit_disk":
                self.n_intf[frame.intf] -= 1
            elif self.active:
                # Recomputed from the frames still on the air: no drift from adding
                # and subtracting powers.
                self.interference = np.sum([f.power for f in self.active.values()], axis=0)
            else:
                self.interference = np.zeros(self.n)
            failed = mine & ~self.lock_ok
            status[failed] = self.lock_reason[failed]
            ok = mine & self.lock_ok
            if self.level == "sinr":
                low = ok & (self.lock_min_sinr < self.sinr_thr)
                status[low] = _SINR
                ok &= ~low
            self.locked[mine] = False
        if frame.kept is not None:
            lost = ok & ~frame.kept
            status[lost] = _LOSS
            ok &= frame.kept

        if frame.sensed:
            detect = frame.detect
            self.n_sensed[detect] -= 1
            now_idle = detect & (self.n_sensed == 0)
            self.idle_since[now_idle] = self.env.now
            if self.mac.kind == "csma":
                resume = now_idle & self.dcf_waiting
                if resume.any():
                    start = self.env.now + self.mac.difs_s
                    for b in np.flatnonzero(resume).tolist():
                        self._dcf_count(b, start)

        message = frame.message
        if message.ok is None:
            message.ok = ok
            message.reason = status
        else:
            assert message.reason is not None
            newly = message.ok & ~ok
            message.reason[newly] = status[newly]
            message.ok &= ok
        st = self.states[a]
        st.in_tx = False
        if message.next_frame < len(message.frames):
            self._begin_access(a)
            return
        self._finish_message(a, message)
        self._next_message(a)

    def _finish_message(self, a: int, message: _Message) -> None:
        medium = self.medium
        assert message.ok is not None and message.reason is not None
        counts = np.bincount(message.reason[self.not_self[a]], minlength=7)
        counters = medium.counters
        for code, name in _REASON_FIELDS:
            if counts[code]:
                setattr(counters, name, getattr(counters, name) + int(counts[code]))
        receivers = np.flatnonzero(message.ok)
        if receivers.size == 0:
            return
        now = self.env.now
        delays_s = medium._distances_m[a, receivers] / self.cfg.propagation_speed_mps
        payload, size, sent_s = message.payload, message.size_bytes, message.sent_s
        deliveries = [
            Delivery(a, int(b), payload, size, sent_s, now + float(d))
            for b, d in zip(receivers, delays_s, strict=True)
        ]
        done = self.env.timeout(float(delays_s.max()), value=deliveries)
        done.callbacks.append(medium._deliver)

    def _loss_kept(self, sender: int) -> np.ndarray | None:
        """Draw this frame's loss outcomes as a mask over all nodes (True = kept).

        Same draws, in the same order, as the default level's per-sender stream.
        """
        medium = self.medium
        model = medium._loss_model
        if model == "none":
            return None
        loss = self.cfg.loss
        rng = medium._sender_rngs[sender]
        n = self.n
        if model == "bernoulli":
            return rng.random(n) >= loss.p
        u_loss = rng.random(n)
        u_step = rng.random(n)
        link_bad = medium._link_bad
        assert link_bad is not None
        bad = link_bad[sender]
        kept = u_loss >= np.where(bad, loss.loss_bad, loss.loss_good)
        neighbours = medium._neighbours[sender]
        u = u_step[neighbours]
        b = bad[neighbours]
        link_bad[sender, neighbours] = np.where(b, u >= loss.p_bad_to_good, u < loss.p_good_to_bad)
        return kept


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array

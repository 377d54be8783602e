"""Shared broadcast medium over a static unit-disk network, on SimPy.

The medium knows only positions, sizes and opaque payloads (as ns-3's channel does);
it never looks inside a payload. Each node owns one `Radio` with one way in
(`Radio.send`) and one way out (`Radio.inbox`, a `simpy.Store` of `Delivery`).

Timing: a frame of ``size_bytes`` sent at ``t`` by node ``a`` ends at receiver ``b``
at ``t + airtime + d(a, b) / c`` with ``airtime = preamble_s + 8 * size_bytes /
bitrate_bps``. There is no MAC, no collision and no half-duplex constraint at this
level: those are later levels of the design, built on top.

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
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numpy as np
import simpy

from netsim.config import ChannelConfig

__all__ = ["ChannelCounters", "Delivery", "Medium", "Radio"]


class Delivery(NamedTuple):
    """One frame as received by one node (immutable; a tuple, cheap to make per receiver).

    Attributes:
        sender: Id of the transmitting node.
        receiver: Id of the receiving node.
        payload: The sender's opaque payload, passed by reference (not copied).
        size_bytes: Frame size.
        sent_s: Simulation time at which the transmission started.
        arrival_s: Time at which the end of the frame reached this receiver:
            ``sent_s + airtime + distance / propagation_speed``.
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

    Attributes:
        transmissions: Frames sent.
        bytes_sent: Sum of frame sizes sent.
        airtime_s: Sum of frame airtimes sent.
        receptions: Deliveries put into inboxes (counted when the frame ends).
        drops_range: Per frame, the number of nodes other than the sender beyond
            ``range_m``, summed over frames (counted at send time).
        drops_loss: In-range receivers that the loss model dropped (counted at send
            time, when the loss is drawn).
    """

    transmissions: int = 0
    bytes_sent: int = 0
    airtime_s: float = 0.0
    receptions: int = 0
    drops_range: int = 0
    drops_loss: int = 0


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
        """Start broadcasting a frame now.

        Args:
            payload: Opaque object handed unchanged to every receiver.
            size_bytes: Frame size in bytes (a non-negative integer); sets the
                airtime.

        Raises:
            ValueError: If `size_bytes` is negative.
            TypeError: If `size_bytes` is not an integer.
        """
        self._medium._transmit(self.node, payload, size_bytes)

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
    """Static unit-disk broadcast channel with propagation delay and per-link loss.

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
        """Return the airtime of a frame: ``preamble_s + 8 * size_bytes / bitrate_bps``.

        Args:
            size_bytes: Frame size in bytes.

        Returns:
            Airtime in seconds.
        """
        return self.config.preamble_s + 8.0 * size_bytes / self.config.bitrate_bps

    def counts(self) -> dict[str, float | int]:
        """Return the counters as a dict of plain Python scalars.

        Returns:
            Keys ``transmissions``, ``bytes_sent``, ``airtime_s``, ``receptions``,
            ``drops_range``, ``drops_loss``.
        """
        c = self.counters
        return {
            "transmissions": int(c.transmissions),
            "bytes_sent": int(c.bytes_sent),
            "airtime_s": float(c.airtime_s),
            "receptions": int(c.receptions),
            "drops_range": int(c.drops_range),
            "drops_loss": int(c.drops_loss),
        }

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
        airtime = self.airtime_s(size)
        counters = self.counters
        counters.transmissions += 1
        counters.bytes_sent += size
        counters.airtime_s += airtime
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
        deliveries = [
            Delivery(sender, int(b), payload, size, now, now + (airtime + float(d)))
            for b, d in zip(receivers, delays_s, strict=True)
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


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array

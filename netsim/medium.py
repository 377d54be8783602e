"""Shared broadcast medium over a static network, on SimPy: the parts wired together.

The medium knows only positions, sizes and opaque payloads (as ns-3's channel does);
it never looks inside a payload. Each node owns one `Radio` with one way in
(`Radio.send`) and one way out (`Radio.take_arrived`, with `Radio.arrival` to wait).
`netsim.interface` states this contract as Protocols.

Levels (chosen once, when the medium is built, from `ChannelConfig`):

- Default level (``reception="ideal"``, ``mac.kind="none"``, no fragmentation): a frame
  of ``size_bytes`` sent at ``t`` by node ``a`` ends at receiver ``b`` at
  ``t + airtime + d(a, b) / c``. No MAC, no collision, no half-duplex; sends never
  queue (`netsim.transmitter.DirectTransmitter`).
- Contention levels (anything else): each radio has a MAC (`netsim.mac`) and a
  one-message queue, frames occupy the channel, and receivers apply the configured
  reception model (`netsim.reception`: ``ideal``, ``unit_disk`` or ``sinr``); see
  `Medium` for the exact semantics.

Randomness and common random numbers: at construction the medium spawns
``n_nodes + 1`` child generators from the `rng` it is given (one call to
``rng.spawn``): child ``a < n_nodes`` belongs to sender ``a``; the last child draws
the initial Gilbert-Elliott link states (either model). For every frame, sender ``a``
draws a fixed-length vector of ``n_nodes`` uniforms indexed by receiver id for the loss
decision and, for both Gilbert-Elliott models, a second such vector for the state
transition, whether or not those receivers are in range (`netsim.loss`); the loss
model is told the frame's start time, which only the time-based Gilbert-Elliott reads.
So the m-th frame of sender ``a`` sees the same draws whatever any other node did, and
two protocols that send different numbers of frames face identical channel luck on the
frames they share.

Contention levels then make one more ``rng.spawn(2 * n_nodes + 1)`` call, after the
first: child ``a`` is node ``a``'s MAC stream (jitter, backoff), child ``n_nodes + a``
its fading stream (one vector of ``n_nodes`` gains per frame it sends), and the last
child draws the shadowing matrix. The default level makes no second call, so it
leaves `rng`'s spawn counter after the first call. The ``sinr`` level with an
error-rate model makes a third, ``rng.spawn(n_nodes)``: child ``a`` draws, for every
frame sender ``a`` sends, one vector of ``n_nodes`` uniforms that its receivers compare
with the frame's success probability.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence

import networkx as nx
import numpy as np
import simpy

from netsim.config import ChannelConfig
from netsim.loss import LOSSES
from netsim.mobility import Mobility
from netsim.radio import Broadcast, ChannelCounters, Delivery, Meter, Radio, Transmitter
from netsim.reception_chunks import reception_class
from netsim.topology import Topology, pairwise_distances, validated_positions
from netsim.trace import NoTrace, Observer
from netsim.transmitter import ContentionTransmitter, DirectTransmitter

__all__ = ["TOPOLOGY_SAMPLE_S", "ChannelCounters", "Delivery", "Medium", "Radio"]

TOPOLOGY_SAMPLE_S = 0.1
"""Mobile nodes: the link graph is sampled this often (s) to count its changes."""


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
        observer: Told of every frame, its outcome at every node and the end of its
            message (`netsim.trace.FrameTrace` keeps them); default `NoTrace`, which
            does nothing. It never changes what the medium does.

    Attributes:
        env: The SimPy environment.
        config: The channel configuration.
        n_nodes: Number of nodes.
        counters: Running `ChannelCounters`; `counts` gives them as a plain dict.
        observer: The frame observer the medium was built with.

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
        observer: Observer | None = None,
        mobility: Mobility | None = None,
    ) -> None:
        positions = validated_positions(positions_m)
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.env = env
        self.config = config
        n = self.n_nodes = int(positions.shape[0])
        self._meter = Meter()
        self.counters = self._meter.counters
        self.observer = observer if observer is not None else NoTrace()

        # One spawn call, children in a fixed order: per-sender streams first, the
        # link-state stream last, so adding a stream later means appending it.
        children = rng.spawn(n + 1)
        default = config.is_default_level()
        streams = None if default else rng.spawn(2 * n + 1)

        chunked = config.reception == "sinr" and config.phy.error_model != "threshold"
        if streams is not None and chunked:
            # The error-rate draws, one stream per sender, appended (a third call).
            streams = streams + rng.spawn(n)
        distances = pairwise_distances(positions)
        reception = reception_class(config)(config, distances, streams)
        topology = Topology(positions, distances, reception.in_range, config.propagation_speed_mps)
        self._topology = topology
        loss = LOSSES[config.loss.model](
            config.loss, children[:n], children[n], topology.neighbours
        )

        self._reception = reception
        self._mobility = mobility if mobility is not None and mobility.moving else None
        self._links = np.triu(reception.in_range | reception.in_range.T, k=1)
        self._next_sample_s = TOPOLOGY_SAMPLE_S
        before = self._move if self._mobility is not None else None

        self._radios: list[Radio | None] = [None] * n
        self._transmitter: Transmitter
        if default:
            self._transmitter = DirectTransmitter(
                env, config, topology, loss, self._meter, self._deliver, self.observer, before
            )
        else:
            assert streams is not None
            self._transmitter = ContentionTransmitter(
                env,
                config,
                topology,
                reception,
                loss,
                streams[:n],
                self._meter,
                self._deliver,
                self.observer,
                before,
            )

    # Topology -------------------------------------------------------------------

    @property
    def positions_m(self) -> np.ndarray:
        """Read-only ``(n_nodes, 2)`` array of node positions."""
        return self._topology.positions_m

    @property
    def distances_m(self) -> np.ndarray:
        """Read-only ``(n_nodes, n_nodes)`` matrix of pairwise distances."""
        return self._topology.distances_m

    def neighbours(self, node: int) -> np.ndarray:
        """Return the nodes that hear `node`.

        Args:
            node: Node id.

        Returns:
            Read-only, ascending integer array of the nodes in range of `node`
            (at distance ``<= range_m`` but at the ``sinr`` level), excluding
            `node` itself.
        """
        return self._topology.neighbours[self._check_node(node)]

    def graph(self) -> nx.Graph:
        """Return the connectivity graph.

        Returns:
            A new undirected `networkx.Graph` with nodes ``0..n_nodes-1`` (attribute
            ``pos``: ``(x, y)`` in metres) and an edge, with attribute
            ``distance_m``, between every pair in range.
        """
        return self._topology.graph()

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
            radio = Radio(self.env, node, self._transmitter)
            self._radios[node] = radio
        return radio

    def send_each(self, sends: Sequence[tuple[int, object, int]]) -> None:
        """Each (node, payload, size in bytes) sent by the node's radio, in turn, now.

        The same as ``radio(node).send(payload, size)`` for each in this order, for a
        driver that sends many messages at one instant: on the default level with whole
        broadcasts (`collect_broadcasts`) without the per-message calls.
        """
        radios = self._radios
        for node, _, _ in sends:
            if type(node) is not int or not 0 <= node < self.n_nodes or radios[node] is None:
                self.radio(node)  # checks the node, makes its radio
        self._transmitter.send_each(sends)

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
        if self._mobility is not None:
            self._sample_graph(self.env.now)
        return self._meter.counts(self.env.now)

    # Internals ------------------------------------------------------------------

    def _move(self, a: int) -> None:
        """Before a frame of `a` starts: the nodes are where the mobility model says."""
        assert self._mobility is not None
        now = self.env.now
        self._sample_graph(now)
        positions = self._mobility.positions_at(now)
        delta = positions - positions[a]
        distances = np.sqrt(delta[:, 0] * delta[:, 0] + delta[:, 1] * delta[:, 1])
        in_range = self._reception.update_row(a, distances).copy()
        self._topology.update_row(a, positions, distances, in_range)

    def _sample_graph(self, until_s: float) -> None:
        """Count the link changes of the graph sampled every `TOPOLOGY_SAMPLE_S` up to now.

        The samples fall on a fixed grid, whatever the traffic, so two protocols on the
        same world count the same changes; a pair's link is its state in the
        reception model (range, or mean power) at the sample.
        """
        assert self._mobility is not None
        while self._next_sample_s <= until_s:
            positions = self._mobility.positions_at(self._next_sample_s)
            delta = positions[:, None, :] - positions[None, :, :]
            distances = np.sqrt(delta[..., 0] * delta[..., 0] + delta[..., 1] * delta[..., 1])
            links = np.array(
                [self._reception.update_row(a, distances[a]) for a in range(self.n_nodes)]
            )
            links = np.triu(links | links.T, k=1)
            self.counters.topology_changes += int(np.count_nonzero(links != self._links))
            self._links = links
            self._next_sample_s += TOPOLOGY_SAMPLE_S

    def _check_node(self, node: int) -> int:
        node = operator.index(node)
        if not 0 <= node < self.n_nodes:
            raise ValueError(f"node={node} is outside the allowed range [0, {self.n_nodes - 1}]")
        return node

    def collect_broadcasts(self) -> Callable[[], list[Broadcast]] | None:
        """From now on, keep each message whole for a reader instead of the radios' inboxes.

        Offered on the default level (ideal reception, no MAC) without a trace: a
        message then costs one `Broadcast` record, not one `Delivery` per receiver,
        and no radio's inbox or arrival event sees it. For a reader that drains every
        radio at the same instants anyway (the sync driver).

        Returns:
            The function that returns, and forgets, the broadcasts delivered since
            its last call, in delivery order; or None where this is not offered
            (then nothing changes).
        """
        transmitter = self._transmitter
        # A trace records each frame's deliveries (`FrameTrace` is a `NoTrace` too).
        if not isinstance(transmitter, DirectTransmitter) or type(self.observer) is not NoTrace:
            return None
        self._in_flight: list[tuple[float, Broadcast]] = []
        transmitter.bulk = self._in_flight
        return self._take_broadcasts

    def broadcasts_in_flight(self) -> int:
        """How many whole broadcasts are on the air, not yet handed out."""
        return len(getattr(self, "_in_flight", ()))

    def _take_broadcasts(self) -> list[Broadcast]:
        """The broadcasts whose frame has ended by now, in the order of their ends.

        No event is scheduled per frame: a frame that ended by now is delivered, as
        the frame's end event would have fired before this call (the reader runs after
        the instant's frames; frames started now end later). Ties in end time keep
        their sending order, as SimPy's events of one instant do.
        """
        now = self.env.now
        flight = self._in_flight
        if not flight:
            return []
        if all(end <= now for end, _ in flight):
            ended, flight[:] = list(flight), []
        else:
            ended = [f for f in flight if f[0] <= now]
            flight[:] = [f for f in flight if f[0] > now]
        ended.sort(key=lambda f: f[0])  # stable: sending order within an end time
        taken = [broadcast for _, broadcast in ended]
        self.counters.receptions += sum(int(b.receivers.size) for b in taken)
        return taken

    def _deliver(self, event: simpy.Event) -> None:
        deliveries: list[Delivery] = event.value
        radios = self._radios
        for delivery in deliveries:
            (radios[delivery.receiver] or self.radio(delivery.receiver)).receive(delivery)
        self.counters.receptions += len(deliveries)

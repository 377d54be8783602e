"""The medium as the agents see it, as Protocols: what any channel backend implements.

`Channel` is the whole network (`netsim.medium.Medium` implements it); `Port` is one
node's attachment to it (`netsim.radio.Radio`). An agent process only ever sends
through its port, waits on `Port.arrival` or `Port.when_idle`, and drains
`Port.take_arrived`; the run reads the topology and the counters from the channel.
Another backend (for instance one driving ns-3) implements these two Protocols and
nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import networkx as nx
    import numpy as np
    import simpy

    from netsim.radio import Delivery

__all__ = ["Channel", "Port"]


@runtime_checkable
class Port(Protocol):
    """One node's radio: one way in, one way out.

    Attributes:
        node: Id of the node that owns this port.
    """

    node: int

    def send(self, payload: object, size_bytes: int) -> None:
        """Broadcast `payload`, an opaque object, as a message of `size_bytes` bytes.

        The channel never looks inside `payload`; every receiver gets the same object.
        """
        ...

    def when_idle(self) -> simpy.Event:
        """Return an event that fires once this port has nothing queued or on the air."""
        ...

    def arrival(self) -> simpy.Event:
        """Return an event that succeeds once at least one delivery is waiting.

        It removes nothing; while one is pending, calls return the same event; if a
        delivery is already waiting, the event returned is already triggered.
        """
        ...

    def take_arrived(self) -> list[Delivery]:
        """Remove and return every waiting delivery, sorted by ``(sender, sent_s)``."""
        ...


@runtime_checkable
class Channel(Protocol):
    """The shared medium: topology, timing and counters, and one `Port` per node.

    Attributes:
        n_nodes: Number of nodes.
    """

    n_nodes: int

    @property
    def positions_m(self) -> np.ndarray:
        """Read-only ``(n_nodes, 2)`` array of node positions in metres."""
        ...

    def radio(self, node: int) -> Port:
        """Return the port of `node` (the same object on every call)."""
        ...

    def neighbours(self, node: int) -> np.ndarray:
        """Return the ascending array of nodes that can receive `node`'s frames."""
        ...

    def graph(self) -> nx.Graph:
        """Return the connectivity graph (node attribute ``pos``, edge ``distance_m``)."""
        ...

    def airtime_s(self, size_bytes: int) -> float:
        """Return the on-air time of a message of `size_bytes` (access waits excluded)."""
        ...

    def counts(self) -> dict[str, float | int]:
        """Return the channel counters so far as plain Python scalars."""
        ...

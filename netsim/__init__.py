"""netsim: a radio network on SimPy that knows positions, sizes and opaque payloads.

It never imports the task-allocation packages. Build a `Medium` from a
`ChannelConfig`, node positions and a `numpy.random.Generator`; each node then sends
with ``medium.radio(i).send(payload, size_bytes)`` and receives `Delivery` objects in
``medium.radio(i).inbox``.
"""

from netsim.config import ChannelConfig, LossConfig
from netsim.medium import ChannelCounters, Delivery, Medium, Radio

__all__ = ["ChannelConfig", "ChannelCounters", "Delivery", "LossConfig", "Medium", "Radio"]

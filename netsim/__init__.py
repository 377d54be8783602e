"""netsim: a radio network on SimPy that knows positions, sizes and opaque payloads.

It never imports the task-allocation packages. Build a `Medium` from a
`ChannelConfig` (directly, or from a scenario's plain dict with
`channel_config_from_mapping`), node positions and a `numpy.random.Generator`; each
node then sends with ``medium.radio(i).send(payload, size_bytes)``, waits with
``yield medium.radio(i).arrival()`` and takes its `Delivery` objects with
``medium.radio(i).take_arrived()``. `netsim.interface` states that contract.

Modules: `netsim.config` (validated settings) and `netsim.presets`; `netsim.medium`
wires `netsim.topology`, `netsim.reception`, `netsim.mac`, `netsim.loss` and
`netsim.phy` into a transmitter (`netsim.transmitter`) behind each `Radio`
(`netsim.radio`); `netsim.trace` observes every frame when asked (`FrameTrace`).
"""

from netsim.config import (
    PRESETS,
    ChannelConfig,
    ChannelConfigError,
    LossConfig,
    MacConfig,
    PhyConfig,
    channel_config_from_mapping,
)
from netsim.interface import Channel, Port
from netsim.medium import ChannelCounters, Delivery, Medium, Radio
from netsim.radio import Broadcast
from netsim.trace import FrameTrace, NoTrace

__all__ = [
    "PRESETS",
    "Broadcast",
    "Channel",
    "ChannelConfig",
    "ChannelConfigError",
    "ChannelCounters",
    "Delivery",
    "FrameTrace",
    "LossConfig",
    "MacConfig",
    "Medium",
    "NoTrace",
    "PhyConfig",
    "Port",
    "Radio",
    "channel_config_from_mapping",
]

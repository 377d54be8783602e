"""netsim: a radio network on SimPy that knows positions, sizes and opaque payloads.

It never imports the task-allocation packages. Build a `Medium` from a
`ChannelConfig` (directly, or from a scenario's plain dict with
`channel_config_from_mapping`), node positions and a `numpy.random.Generator`; each
node then sends with ``medium.radio(i).send(payload, size_bytes)`` and receives
`Delivery` objects in ``medium.radio(i).inbox``.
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
from netsim.medium import ChannelCounters, Delivery, Medium, Radio

__all__ = [
    "PRESETS",
    "ChannelConfig",
    "ChannelConfigError",
    "ChannelCounters",
    "Delivery",
    "LossConfig",
    "MacConfig",
    "Medium",
    "PhyConfig",
    "Radio",
    "channel_config_from_mapping",
]

"""The protocols: when an agent sends, what, and which extra work the drivers do for it.

One module per protocol; a new protocol is a new module and one line in `PROTOCOLS`.

- ``cbba``: a full message every round.
- ``ed-cbba``: Eq. 6 of the ED-CBBA paper, a full message iff y or z changed.
- ``ed-cbba-stale``: ED-CBBA, plus a full message when a neighbour's message shows it
  missed what this agent last broadcast.
- ``ed-cbba-heartbeat``: ED-CBBA, plus a full message every ``period_rounds`` rounds.
- ``ed-cbba-digest``: this project's loss-robust protocol (`edcbba.protocols.digest`).
"""

from edcbba.protocols.base import Observation, Protocol, Send
from edcbba.protocols.cbba import AlwaysSend
from edcbba.protocols.digest import DigestTrickle
from edcbba.protocols.ed_cbba import SendOnChange
from edcbba.protocols.heartbeat import Heartbeat
from edcbba.protocols.registry import (
    PROTOCOLS,
    make_protocol,
    parse_protocol,
    protocol_parameters,
)
from edcbba.protocols.stale import SendOnChangeOrStale

__all__ = [
    "PROTOCOLS",
    "AlwaysSend",
    "DigestTrickle",
    "Heartbeat",
    "Observation",
    "Protocol",
    "Send",
    "SendOnChange",
    "SendOnChangeOrStale",
    "make_protocol",
    "parse_protocol",
    "protocol_parameters",
]

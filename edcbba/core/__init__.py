"""Pure CBBA / ED-CBBA logic: scoring, bundle construction, consensus, convergence.

Symbols of the papers map to names once, here:

- y  -> ``winning_bids``: the best bid an agent knows of, per task.
- z  -> ``winners``: the agent it believes holds each task (``NO_WINNER`` if none).
- s  -> ``timestamps``: when it last heard (directly or relayed) from each agent.
- b  -> ``bundle``: the tasks it has bid on, in the order it added them.
- p  -> ``path``: the same tasks in the order it would visit them.
- K  -> ``bundle_size``.

No SimPy, no netsim, no I/O: functions over plain numpy arrays, time passed in.
"""

from edcbba.core.bundle import build_bundle, release_outbid
from edcbba.core.consensus import LEAVE, RESET, UPDATE, apply_message, decide
from edcbba.core.convergence import allocation_conflicts, is_converged
from edcbba.core.greedy import sequential_greedy
from edcbba.core.score import TimeDiscountedReward, World
from edcbba.core.state import NO_WINNER, AgentState

__all__ = [
    "LEAVE",
    "NO_WINNER",
    "RESET",
    "UPDATE",
    "AgentState",
    "TimeDiscountedReward",
    "World",
    "allocation_conflicts",
    "apply_message",
    "build_bundle",
    "decide",
    "is_converged",
    "release_outbid",
    "sequential_greedy",
]

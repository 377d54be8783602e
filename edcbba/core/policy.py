"""When to send: the only difference between CBBA and ED-CBBA."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


class SendPolicy(Protocol):
    """Decides, at the start of a round, whether an agent broadcasts its state."""

    name: str

    def should_send(self, changed: bool, round_index: int) -> bool:
        """Whether to broadcast in this round.

        Args:
            changed: the agent's winning bids or winners differ from the previous round's.
            round_index: the round number, from 0.
        """
        ...


@dataclass(frozen=True)
class AlwaysSend:
    """CBBA: every agent broadcasts every round."""

    name: str = "cbba"

    def should_send(self, changed: bool, round_index: int) -> bool:  # noqa: D102
        return True


@dataclass(frozen=True)
class SendOnChange:
    """ED-CBBA (Eq. 6 of the ED-CBBA paper): broadcast iff y_i(t) != y_i(t-1) or z_i(t) != z_i(t-1).

    Because an agent broadcasts whenever its state changes, "the previous round's state"
    is also the last state it broadcast. On a lossy channel a lost message is never
    repeated, so this policy can stall short of agreement.
    """

    name: str = "ed-cbba"

    def should_send(self, changed: bool, round_index: int) -> bool:  # noqa: D102
        return changed


POLICIES: dict[str, type] = {"cbba": AlwaysSend, "ed-cbba": SendOnChange}


def get_policy(name: str) -> SendPolicy:
    """The send policy of the protocol called ``name``."""
    try:
        return POLICIES[name]()
    except KeyError:
        raise ValueError(
            f"protocol {name!r} is unknown; allowed: {', '.join(sorted(POLICIES))}"
        ) from None

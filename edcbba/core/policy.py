"""When to send, and what: the only difference between the protocols.

Every protocol runs the same bundle construction and consensus; they differ in what an
agent broadcasts at the start of a round (sync mode) or after handling a message (async
mode): its full state (y, z, s), a small digest of (y, z), or nothing.

- ``cbba``: a full message every round.
- ``ed-cbba``: Eq. 6 of the ED-CBBA paper, a full message iff y or z changed.
- ``ed-cbba-stale``: ED-CBBA, plus a full message when a neighbour's message shows it
  missed what this agent last broadcast.
- ``ed-cbba-heartbeat``: ED-CBBA, plus a full message every ``period_rounds`` rounds.
- ``ed-cbba-digest``: this project's loss-robust protocol. ED-CBBA plus the stale-evidence
  repair, plus a digest beacon (a hash of y and z) on a Trickle-like timer (RFC 6206): the
  interval stays at ``min_interval`` while the agent is at odds with a neighbour (it heard
  an inconsistency, or its own news has not yet been shown back by a matching digest) and
  doubles after each beacon up to ``max_interval`` once agreement is seen, so a settled
  team costs a few bytes now and then. A digest that differs from the receiver's own
  makes the receiver send its full state (if it has not just done so), and the
  stale-evidence rule then brings the missing information back. Relays every neighbour
  already heard are skipped (``prune_relays``), and equal timestamps that would deadlock
  two views are broken (``break_ties``, see ``edcbba.core.consensus.tie_updates``).

Each protocol is a dataclass of its parameters with one instance per agent (its timers).
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import re
from dataclasses import dataclass, field
from typing import Any, ClassVar


class Send(enum.IntEnum):
    """What an agent puts on the air this time."""

    NOTHING = 0
    FULL = 1
    DIGEST = 2


@dataclass(slots=True)
class Observation:
    """What an agent knows when it decides whether to send.

    Attributes:
        round_index: the round (sync) or the number of decisions so far (async).
        changed: its winning bids or winners differ from when it last decided.
        stale_neighbour: a full message it just applied shows the sender had not
            received what this agent last broadcast (that information would still
            change the sender's view).
        digest_mismatch: a digest it just received differs from its own state's.
        covered_relay: it changed only by adopting what some neighbours broadcast, and
            every neighbour it knows of is a neighbour of each of them (so, barring
            loss, already has it): the self-pruning rule of flooding.
        rebroadcast: the consensus rules ask for a rebroadcast. Always true in sync mode
            (CBBA sends every round); in async mode, ACBBA's table decides.
        digest_match: it heard digests and every one equalled its own state's.
    """

    round_index: int
    changed: bool
    stale_neighbour: bool = False
    digest_mismatch: bool = False
    covered_relay: bool = False
    rebroadcast: bool = True
    digest_match: bool = False


@dataclass
class Protocol:
    """Base of the send policies; subclasses set ``name`` and ``summary``."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    #: Whether the glue must compute stale-neighbour evidence / handle digests.
    uses_evidence: ClassVar[bool] = False
    uses_digests: ClassVar[bool] = False
    #: Async mode: stamp its own bids with the sending time (``asyncmode._vouched``).
    vouches: ClassVar[bool] = False

    @property
    def uses_pruning(self) -> bool:
        """Whether the glue must track neighbourhoods and compute ``covered_relay``."""
        return False

    @property
    def breaks_ties(self) -> bool:
        """Whether consensus takes the sender's entry where equal stamps deadlock two views.

        See :func:`edcbba.core.consensus.tie_updates`; sync mode only.
        """
        return False

    def decide(self, obs: Observation) -> Send:
        """What to send now."""
        raise NotImplementedError

    def next_decision(self) -> int | None:
        """The round at which this agent wants to decide again even if nothing arrives.

        Its timers, in async mode; None if it only reacts to messages.
        """
        return None


@dataclass
class AlwaysSend(Protocol):
    """CBBA: every agent broadcasts every round."""

    name: ClassVar[str] = "cbba"
    summary: ClassVar[str] = "CBBA: every agent broadcasts its full state every round"

    def decide(self, obs: Observation) -> Send:  # noqa: D102
        return Send.FULL if obs.rebroadcast or obs.changed else Send.NOTHING

    def next_decision(self) -> int | None:  # noqa: D102
        return None


@dataclass
class SendOnChange(Protocol):
    """ED-CBBA (Eq. 6): broadcast iff y_i(t) != y_i(t-1) or z_i(t) != z_i(t-1).

    An agent broadcasts whenever its state changes, so "the previous round's state" is
    also the last state it broadcast. On a lossy channel a lost message is never
    repeated, so this policy can stall short of agreement.
    """

    name: ClassVar[str] = "ed-cbba"
    summary: ClassVar[str] = "ED-CBBA (the paper's Eq. 6): full state only when y or z changed"

    def decide(self, obs: Observation) -> Send:  # noqa: D102
        return Send.FULL if obs.changed else Send.NOTHING


@dataclass
class SendOnChangeOrStale(Protocol):
    """ED-CBBA plus a repeat when a neighbour shows it missed the last broadcast."""

    name: ClassVar[str] = "ed-cbba-stale"
    summary: ClassVar[str] = (
        "ED-CBBA + full state again when a neighbour's message shows it missed ours"
    )
    uses_evidence: ClassVar[bool] = True

    def decide(self, obs: Observation) -> Send:  # noqa: D102
        return Send.FULL if obs.changed or obs.stale_neighbour else Send.NOTHING


@dataclass
class Heartbeat(Protocol):
    """ED-CBBA plus a full broadcast whenever ``period_rounds`` rounds passed without one."""

    name: ClassVar[str] = "ed-cbba-heartbeat"
    summary: ClassVar[str] = "ED-CBBA + full state every period_rounds rounds of silence"
    period_rounds: int = 3
    _last_full: int = field(default=-(10**9), repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.period_rounds, int) or self.period_rounds < 1:
            raise ValueError(f"period_rounds = {self.period_rounds!r}: must be an integer >= 1")

    def decide(self, obs: Observation) -> Send:  # noqa: D102
        if obs.changed or obs.round_index - self._last_full >= self.period_rounds:
            self._last_full = obs.round_index
            return Send.FULL
        return Send.NOTHING

    def next_decision(self) -> int | None:  # noqa: D102
        return self._last_full + self.period_rounds


@dataclass
class DigestTrickle(Protocol):
    """ED-CBBA + stale-evidence repair + digest beacons on a Trickle-like timer."""

    name: ClassVar[str] = "ed-cbba-digest"
    summary: ClassVar[str] = (
        "ED-CBBA + repeat on stale evidence + (y, z)-hash beacons every min..max_interval "
        "rounds (min while at odds with a neighbour, doubling once agreement is seen; "
        "mismatch -> full state) + skip relays all neighbours already heard (prune_relays) "
        "+ break equal-timestamp deadlocks (break_ties)"
    )
    uses_evidence: ClassVar[bool] = True
    uses_digests: ClassVar[bool] = True
    vouches: ClassVar[bool] = True
    min_interval: int = 1
    max_interval: int = 4
    prune_relays: bool = True
    break_ties: bool = True
    _interval: int = field(default=1, repr=False)
    _next_beacon: int = field(default=0, repr=False)
    _last_full: int = field(default=-(10**9), repr=False)
    _at_odds: bool = field(default=False, repr=False)

    def __post_init__(self) -> None:
        for key in ("min_interval", "max_interval"):
            value = getattr(self, key)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{key} = {value!r}: must be an integer >= 1")
        if self.max_interval < self.min_interval:
            raise ValueError(
                f"max_interval = {self.max_interval}: must be >= min_interval "
                f"({self.min_interval})"
            )
        for key in ("prune_relays", "break_ties"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key} = {getattr(self, key)!r}: must be true or false")
        self._interval = self.min_interval

    @property
    def uses_pruning(self) -> bool:  # noqa: D102
        return self.prune_relays

    @property
    def breaks_ties(self) -> bool:  # noqa: D102
        return self.break_ties

    def decide(self, obs: Observation) -> Send:  # noqa: D102
        r = obs.round_index
        repair = obs.stale_neighbour or (obs.digest_mismatch and self._last_full < r - 1)
        news = obs.changed and not (self.prune_relays and obs.covered_relay)
        if obs.changed and not news:
            # Nothing to add for the neighbours, but something moved: beacon soon, so
            # that a neighbour which lost the original message shows it.
            self._interval = self.min_interval
            self._next_beacon = r + self._interval
        # At odds with a neighbour: from an inconsistency heard until a digest shows
        # agreement again. Meanwhile the beacon stays at the shortest interval (RFC 6206
        # resets it on every inconsistency heard), so the neighbour at odds keeps
        # hearing this agent's state and the repair goes on even if most frames are lost.
        if obs.stale_neighbour or obs.digest_mismatch:
            self._at_odds = True
        elif obs.digest_match:
            self._at_odds = False
        if self._at_odds:
            self._interval = self.min_interval
            self._next_beacon = min(self._next_beacon, r + self._interval)
        if news or repair:
            self._last_full = r
            # Until a neighbour's digest shows it has this state.
            self._at_odds = True
            # Something moved: listen closely again.
            self._interval = self.min_interval
            self._next_beacon = r + self._interval
            return Send.FULL
        if r >= self._next_beacon:
            if not self._at_odds:
                self._interval = min(2 * self._interval, self.max_interval)
            self._next_beacon = r + self._interval
            return Send.DIGEST
        return Send.NOTHING

    def next_decision(self) -> int | None:  # noqa: D102
        return self._next_beacon


PROTOCOLS: dict[str, type[Protocol]] = {
    cls.name: cls
    for cls in (AlwaysSend, SendOnChange, SendOnChangeOrStale, Heartbeat, DigestTrickle)
}


def protocol_parameters(name: str) -> dict[str, Any]:
    """The tunable parameters of a protocol and their defaults."""
    cls = PROTOCOLS[name]
    return {
        f.name: f.default
        for f in dataclasses.fields(cls)
        if not f.name.startswith("_") and f.default is not dataclasses.MISSING
    }


_CALL = re.compile(r"^\s*([\w.-]+)\s*(?:\((.*)\))?\s*$")


def parse_protocol(text: str) -> tuple[str, dict[str, Any]]:
    """Split ``"name(key=value, ...)"`` into the name and its parameters.

    A protocol with parameters can then be one value of a sweep, e.g.
    ``ed-cbba-heartbeat(period_rounds=10)``.

    Raises:
        ValueError: if the text is not of that form.
    """
    match = _CALL.match(text)
    if not match:
        raise ValueError(f"protocol {text!r}: expected NAME or NAME(key=value, ...)")
    name, args = match.group(1), match.group(2)
    params: dict[str, Any] = {}
    if args and args.strip():
        try:
            call = ast.parse(f"f({args})", mode="eval").body
            assert isinstance(call, ast.Call) and not call.args
            params = {kw.arg: ast.literal_eval(kw.value) for kw in call.keywords}
        except (SyntaxError, ValueError, AssertionError):
            raise ValueError(
                f"protocol {text!r}: parameters must be key=value with literal values"
            ) from None
    return name, params


def make_protocol(text: str, params: dict[str, Any] | None = None) -> Protocol:
    """A fresh instance (one per agent) of the protocol ``text`` names.

    Args:
        text: a protocol name, optionally with parameters: ``name(key=value, ...)``.
        params: more parameters (those in ``text`` win).

    Raises:
        ValueError: unknown protocol, unknown parameter or bad value, naming it.
    """
    name, inline = parse_protocol(text)
    params = {**(params or {}), **inline}
    if name not in PROTOCOLS:
        raise ValueError(f"protocol {name!r} is unknown; allowed: {', '.join(sorted(PROTOCOLS))}")
    allowed = protocol_parameters(name)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(
            f"protocol {name!r} has no parameter {unknown[0]!r}; allowed: "
            f"{', '.join(allowed) or 'none'}"
        )
    return PROTOCOLS[name](**params)

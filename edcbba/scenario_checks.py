"""Keys that no run of a scenario reads: an error, since a key the model ignores lies.

A scenario that writes ``loss: {model: gilbert_elliott, p: 0.3}`` runs without loss
while its results record ``loss_p = 0.3``. So every key the user wrote (in the file or
as a sweep key) must be read by at least one run of the batch: a key written for
``mac.kind: jitter`` is fine in a scenario that sweeps ``channel.mac.kind`` over
``[none, jitter]``. The channel's rules are netsim's (`netsim.readers`); the rules of
the algorithm and world sections are here.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from netsim.readers import explicit_keys, unread_keys

__all__ = ["SELECTORS", "unread_key_errors"]

#: Dotted key -> (does this resolved scenario read it, which settings do[, the setting
#: to change, if not the first word of those]).
SELECTORS: dict[str, tuple[Any, ...]] = {
    "algorithm.min_interval_s": (lambda sc: sc.algorithm.mode == "async", "algorithm.mode async"),
    "algorithm.time_agents": (lambda sc: sc.algorithm.mode == "sync", "algorithm.mode sync"),
    "algorithm.quiet_rounds": (
        lambda sc: sc.algorithm.termination == "quiet" and sc.mission is None,
        "algorithm.termination quiet, without a mission",
    ),
    "algorithm.rounds": (
        lambda sc: sc.algorithm.termination == "rounds" and sc.mission is None,
        "algorithm.termination rounds, without a mission",
    ),
    "algorithm.termination": (
        lambda sc: sc.mission is None,
        "a run without a mission (a mission ends at mission.duration_s)",
        "the mission section",
    ),
    "algorithm.max_rounds": (
        lambda sc: sc.mission is None,
        "a run without a mission (a mission ends at mission.duration_s)",
        "the mission section",
    ),
    "algorithm.failure_timeout_s": (
        lambda sc: sc.mission is not None, "mission mode", "the mission section"
    ),
    "world.tasks.earliest_s": (
        lambda sc: sc.mission is not None, "mission mode", "the mission section"
    ),
    "world.tasks.deadline_s": (
        lambda sc: sc.mission is not None, "mission mode", "the mission section"
    ),
    **{
        key: (
            lambda sc: sc.mission is None,
            "a run without a mission (missions plan from where agents are: use "
            "world.tasks.earliest_s and deadline_s)",
            "the mission section",
        )
        for key in (
            "world.agents.types",
            "world.agents.available_s",
            "world.tasks.types",
            "world.tasks.window_s",
            "world.compatibility",
        )
    },
    "world.agents.link_range_m": (
        lambda sc: sc.world.agents.placement == "chained",
        "world.agents.placement chained",
    ),
}


def _written(scenario: Any, dotted: str) -> bool:
    """Whether the file itself sets `dotted` (not a default)."""
    *path, last = dotted.split(".")
    node = scenario
    for part in path:
        if part not in node.model_fields_set:
            return False
        node = getattr(node, part)
    return last in node.model_fields_set


def unread_key_errors(scenario: Any, points: Iterable[Any]) -> list[str]:
    """One message per key the scenario writes that none of its sweep points reads.

    Args:
        scenario: the scenario as written (with its sweep).
        points: the resolved scenario of every sweep point (iterated once).
    """
    swept = set(scenario.sweep)
    written = {key for key in SELECTORS if key in swept or _written(scenario, key)}
    read: set[str] = set()
    channel_unread: dict[str, str] = {}
    channel_read: set[str] = set()
    seen_channels: set[str] = set()
    for point in points:
        read.update(key for key in written if SELECTORS[key][0](point))
        channel = point.channel
        fingerprint = repr(channel)
        if fingerprint in seen_channels:
            continue
        seen_channels.add(fingerprint)
        unread = unread_keys(channel)
        channel_unread.update(unread)
        channel_read.update(key for key in explicit_keys(channel) if key not in unread)
    messages = [
        _message(scenario, key, SELECTORS[key][1], _setting_names(key))
        for key in sorted(written - read)
    ]
    for key, readers in channel_unread.items():
        if key not in channel_read:
            messages.append(_message(scenario, f"channel.{key}", readers, _CHANNEL_SETTING))
    return messages


_CHANNEL_SETTING = "the channel's models"


def _setting_names(key: str) -> str:
    entry = SELECTORS[key]
    return entry[2] if len(entry) > 2 else entry[1].split(" ")[0]


def _message(scenario: Any, key: str, readers: str, setting: str) -> str:
    how = "swept" if key in scenario.sweep else "given"
    return (
        f"{key} is {how} but no run of this scenario reads it: only {readers} reads it "
        f"(remove the key or change {setting})"
    )

"""Asynchronous consensus: the ACBBA decision rules (Johnson, Ponda, Choi & How 2011).

In asynchronous mode a timestamp belongs to a task, not to an agent: ``bid_times[j]`` is
when the winning bid on task j was made (or last confirmed, or when the entry was last
reset). Receiver i, sender k, task j; m and n are other agents. Each cell says what to do
with the entry (update to the sender's (y, z, t), leave it, reset it, or leave it and
re-stamp it) and whether the receiver should rebroadcast.

The table implemented, row by row (U update, C update confirmed (below), L leave, R
rebroadcast, NR none; "y>" means the sender's bid wins, equal bids going to the lower
agent index as everywhere in this project, so "y=" never arises; t compares t_kj with
t_ij):

| z_kj | z_ij | action |
|---|---|---|
| k | i | y> -> C&R; else leave, re-stamp own bid now, R |
| k | k | t> -> U&R; else L&NR |
| k | m | y> -> C&R; y< and t> -> C&R; y< and t<= -> L&R |
| k | none | C&R |
| i | i | L&NR |
| i | k | reset (stamped now) & R |
| i | m | t> -> reset (stamped now) & R; else L&R |
| i | none | L&R (own empty entry restamped now) |
| m | i | y> and t>= -> U&R; y> and t< -> L&R; else leave, re-stamp own bid now, R |
| m | k | U&R |
| m | m | t> -> U&R; t= -> L&NR; t< -> L&R |
| m | n | y> and t>= -> U&R; y< and t> -> U&R; y< and t<= -> L&R; y> and t< -> L&R |
| m | none | t>= -> U&R; t< -> L&R |
| none | i | leave, re-stamp own bid now, R |
| none | k | U&R |
| none | m | t> -> U&R; else L&NR |
| none | none | L&NR |

C ("update confirmed", :data:`CONFIRM`) takes the sender's claim on its own bid and, when
the claim's time is not newer than the entry it replaces, stamps it with the time the
sender sent the message (``sent_s``): a message in which k names itself shows that k still
held the bid when it sent it. Where the claim is newer it keeps its own time, so C is U
wherever the paper's U already settles the matter by time.

Where this table departs from Johnson et al.'s, and why:

- Rows (k, i), (k, m) and (k, none) confirm the claim they take (C instead of U). The
  paper takes the sender's (y, z, t) as it is, so a claim that wins on its bid against a
  newer entry travels on with its old time and loses, one agent further, to the time
  tests of rows (m, n) and (m, i). Two holders of one task then alternate for ever at
  the agents between them: each message of the higher, older holder reverts its
  neighbours to its claim (row (k, m), y> and t<), the claim loses one hop on (row
  (m, n), y> and t<), and the lower, newer holder leaves it (row (m, i), y> and t<).
  The higher holder would end it by re-stamping its bid (row (m, i), y<) if it heard
  its rival's claim, but its neighbours get the rival's claim and its own message in
  the same batch, apply both, and send once per ``min_interval_s``
  (``edcbba.asyncmode``): what they send is its claim, the last they took. Confirmed,
  the claim carries its holder's sending time, newer than the entry it beat, and the
  rest of the team decides as the holder's neighbours did. Johnson's 2012 thesis
  revises rows (k, i) and (m, i) in the same spirit (as a public reimplementation of
  its Table 4.1 reads it: the winning bid is stamped just past the losing one). The
  sending time is used here instead: a time just past the loser's can be later than
  the holder's own next bid on the task, which row (k, k) would then never take, and
  it is given only to a claim its holder sent, not to a relayed one (row (m, i)), which
  may be a bid released since.
- Row (i, m) answers a claim naming the receiver that is newer than the receiver's own
  entry with an empty entry stamped now, as rows (i, k) and (i, none) do (the paper
  leaves and rebroadcasts). Such a claim is a copy of the receiver's own claim from
  before it gave the task up for a claim with an older time (a neighbour may have
  confirmed the copy at one of the receiver's messages). Rebroadcast, the older entry
  loses to the copy wherever the two meet (row (m, n), y< and t>), and the copies
  circulate for good around the agent they name. The empty entry is newer than every
  copy; the holder, if any, re-stamps its bid when it hears it (row (none, i)), and its
  neighbours confirm it.
- Row (m, m) with an older incoming time leaves the entry and rebroadcasts: the sender
  evidently missed newer information.
- Rows (k, m) and (m, n) compare the bids first, then the times, as written above.
- Rows (m, i) and (m, none) compare times too. A bid that m made and later released
  still circulates with its old time; compared on bids alone it would override newer
  entries at every agent it reaches, and the team would never settle. A relayed claim
  older than the receiver's entry is left, and the receiver rebroadcasts its own. In
  row (m, none) equal times go to the claim, as in row (none, m): entries stamped "now"
  at the same instant tie, and with each side keeping its own the two views stayed
  apart for good, every message answered by no change.
- Row (none, i) re-stamps the receiver's own bid before rebroadcasting it (ACBBA: leave
  and rebroadcast). With its old time the holder's claim would lose, at every third
  agent, to a reset made a moment after the bid, while the holder keeps the task and
  answers every "none" it hears: the task would stay held by one agent and believed
  free by the rest. Re-stamped, the claim is the newer entry and spreads, as row (k, i)
  does for a lower incoming bid.

Protocols that vouch for their bids (``AsyncFeatures.vouches``: the loss-robust
``ed-cbba-digest``) go further, in what is sent rather than in the table: an agent
stamps its own standing bids with the sending time (``edcbba.asyncmode._vouched``), so
every claim it sends is confirmed, not only those a receiver takes against a newer
entry (for them C and U are the same). For them an update that changes only the time
(same winner, same bid) asks for no rebroadcast, and row (i, m) leaves and rebroadcasts
as in the paper: copies of a vouching agent's claims carry its sending times, newer
than the claim it gave the task up for, so the reset would answer every copy still in
flight, and the agent would bid again on the task it had just given up. ACBBA itself
(``cbba`` in async mode) does not vouch: it rebroadcasts whenever the rules say, and
vouched times would echo through the team for ever.
"""

from __future__ import annotations

import itertools

import numpy as np

from edcbba.core.consensus import NOBODY, OTHER, RECEIVER, SENDER, _classify
from edcbba.core.state import NO_WINNER

LEAVE, UPDATE, RESET, RESTAMP, CONFIRM = 0, 1, 2, 3, 4


def acbba_action(
    z_kj: int, z_ij: int, same_other: bool, outbid: bool, newer: bool, same_time: bool
) -> tuple[int, bool]:
    """One cell of the ACBBA table: (action, rebroadcast).

    Args:
        z_kj: whom the sender names: SENDER, RECEIVER, NOBODY or OTHER.
        z_ij: whom the receiver names.
        same_other: both name the same other agent.
        outbid: the sender's bid wins (equal bids to the lower agent index).
        newer: t_kj > t_ij.
        same_time: t_kj == t_ij.
    """
    if z_kj == SENDER:
        # The sender's claim on its own bid, against another entry: confirmed if taken.
        if z_ij == RECEIVER:
            return (CONFIRM, True) if outbid else (RESTAMP, True)
        if z_ij == SENDER:
            return (UPDATE, True) if newer else (LEAVE, False)
        if z_ij == OTHER:
            if outbid or newer:
                return CONFIRM, True
            return LEAVE, True
        return CONFIRM, True
    if z_kj == RECEIVER:
        if z_ij == RECEIVER:
            return LEAVE, False
        if z_ij == SENDER:
            return RESET, True
        if z_ij == OTHER:
            # A copy of our own claim newer than what replaced it: answer with "none, now".
            return (RESET, True) if newer else (LEAVE, True)
        return RESTAMP, True
    if z_kj == OTHER:
        if z_ij == RECEIVER:
            # A relayed bid of m older than our own: m may have released it since.
            if outbid:
                return (UPDATE, True) if (newer or same_time) else (LEAVE, True)
            return RESTAMP, True
        if z_ij == SENDER:
            return UPDATE, True
        if z_ij == OTHER and same_other:
            if newer:
                return UPDATE, True
            return (LEAVE, False) if same_time else (LEAVE, True)
        if z_ij == OTHER:
            if outbid and (newer or same_time):
                return UPDATE, True
            if not outbid and newer:
                return UPDATE, True
            return LEAVE, True
        # z_ij none: a relayed claim older than our empty entry is a released bid; on
        # equal times the claim wins, as in row (none, m).
        return (UPDATE, True) if (newer or same_time) else (LEAVE, True)
    # z_kj none
    if z_ij == RECEIVER:
        # Still in our bundle: claim it anew, or a reset newer than our bid wins everywhere.
        return RESTAMP, True
    if z_ij == SENDER:
        return UPDATE, True
    if z_ij == OTHER:
        return (UPDATE, True) if newer else (LEAVE, False)
    return LEAVE, False


def _compile() -> tuple[np.ndarray, np.ndarray]:
    actions = np.zeros((4, 4, 2, 2, 2, 2), dtype=np.int8)
    rebroadcast = np.zeros((4, 4, 2, 2, 2, 2), dtype=bool)
    for index in itertools.product(range(4), range(4), *([(0, 1)] * 4)):
        zk, zi, *flags = index
        actions[index], rebroadcast[index] = acbba_action(zk, zi, *(bool(f) for f in flags))
    return actions.reshape(-1), rebroadcast.reshape(-1)


_ACTIONS, _REBROADCAST = _compile()


def acbba_decide(
    receiver: int,
    sender: int,
    bids_i: np.ndarray,
    winners_i: np.ndarray,
    times_i: np.ndarray,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    times_k: np.ndarray,
    vouched: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Per task: the ACBBA action and whether it calls for a rebroadcast.

    ``vouched``: the agents vouch for their bids when they send (see the module
    docstring): an update that only moves the time asks for no rebroadcast, and row
    (i, m) leaves.
    """
    zk_cls = _classify(winners_k, receiver, sender)
    zi_cls = _classify(winners_i, receiver, sender)
    outbid = (bids_k > bids_i) | ((bids_k == bids_i) & (winners_k < winners_i))
    index = zk_cls * 4 + zi_cls
    index = index * 2 + (winners_k == winners_i)
    index = index * 2 + outbid
    index = index * 2 + (times_k > times_i)
    index = index * 2 + (times_k == times_i)
    actions, rebroadcast = _ACTIONS[index], _REBROADCAST[index]
    if not vouched:
        return actions, rebroadcast
    # An update that only moves the time (same winner, same bid) is no news: with
    # holders vouching for their bids when they send, rebroadcasting it would echo
    # every message through the whole team for ever.
    refresh = (actions == UPDATE) & (winners_k == winners_i) & (bids_k == bids_i)
    # Row (i, m): a vouched copy of our own claim is always the newer entry.
    refute = (actions == RESET) & (zk_cls == RECEIVER) & (zi_cls == OTHER)
    actions = np.where(refute, LEAVE, actions)
    return actions, rebroadcast & ~refresh


def acbba_apply(
    index: int,
    bids: np.ndarray,
    winners: np.ndarray,
    times: np.ndarray,
    sender: int,
    bids_k: np.ndarray,
    winners_k: np.ndarray,
    times_k: np.ndarray,
    now_s: float,
    vouched: bool = False,
    sent_s: float | None = None,
) -> tuple[bool, bool]:
    """Merge one message into an agent's (y, z, t), in place.

    ``sent_s``: when the sender sent the message, the time a confirmed claim (action
    :data:`CONFIRM`) is stamped with if its own time is not newer than the entry it
    replaces; None leaves confirmed claims their own times (plain updates).

    Returns:
        ``(changed, rebroadcast)``: whether y or z changed, and whether any cell asked
        for a rebroadcast.
    """
    actions, rebroadcast = acbba_decide(
        index, sender, bids, winners, times, bids_k, winners_k, times_k, vouched
    )
    before_bids, before_winners = bids.copy(), winners.copy()
    taken = (actions == UPDATE) | (actions == CONFIRM)
    taken_times = times_k
    if sent_s is not None:
        # A confirmed claim not newer than the entry it replaces is as new as the message.
        late = (actions == CONFIRM) & (times_k <= times)
        taken_times = np.where(late, np.maximum(times_k, sent_s), times_k)
    bids[taken] = bids_k[taken]
    winners[taken] = winners_k[taken]
    times[taken] = taken_times[taken]
    reset = actions == RESET
    bids[reset] = 0.0
    winners[reset] = NO_WINNER
    times[reset] = now_s
    times[actions == RESTAMP] = now_s
    changed = not (np.array_equal(bids, before_bids) and np.array_equal(winners, before_winners))
    return changed, bool(rebroadcast.any())


__all__ = [
    "CONFIRM",
    "LEAVE",
    "NOBODY",
    "OTHER",
    "RECEIVER",
    "RESET",
    "RESTAMP",
    "SENDER",
    "UPDATE",
    "acbba_action",
    "acbba_apply",
    "acbba_decide",
]

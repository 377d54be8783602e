"""The sync consensus phase on whole broadcasts: the cost of a round grows with what changed.

`edcbba.sync.apply_arrived` applies each agent's deliveries of a round in sender order,
batched over receivers: step q applies every agent's q-th message. Here the same steps
run on the medium's `netsim.Broadcast` records (`netsim.Medium.collect_broadcasts`), so
no `Delivery` object is made per receiver, and a message whose (y, z) equals the
receiver's own (y, z) skips Table 1: on equal views every entry leaves or updates to the
same value, so only its timestamps are merged. The views are compared by 128-bit row
hashes (`edcbba.messages.row_digests`), kept for the team's current rows and for every
snapshot the team sends, so the test is O(1) per message and a row is hashed only when
it changes. The result is the same computation as `apply_arrived`: every test compares
the runs row for row.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from edcbba.core.consensus_kernel import apply_round, longest_hops
from edcbba.core.state import TeamState
from edcbba.messages import DigestMessage, HeardDigests, StateMessage, row_digests
from netsim import Broadcast

__all__ = ["BulkArrivals", "RowHashes", "apply_broadcasts", "split_broadcasts"]

#: Snapshots whose row hashes are kept (a message is applied within a round or two).
KEPT_SNAPSHOTS = 4

#: Quiet rounds kept whole before only the last D + 1 are (`QuietRounds.log`).
KEPT_BEFORE_WINDOW = 8


@dataclass
class RowHashes:
    """128-bit hashes of the team's current (y, z) rows and of the snapshots it sends.

    Attributes:
        digests: (N_a, 2) hashes of the team's current (y, z) rows.
        snapshots: per snapshot sent (keyed by the id of its y array, which it keeps
            alive), the hashes of its rows; the last `KEPT_SNAPSHOTS` only.
    """

    digests: np.ndarray
    snapshots: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @classmethod
    def of_team(cls, team: TeamState) -> RowHashes:
        """Hash every row of the team once."""
        return cls(row_digests(team.winning_bids, team.winners, np.arange(len(team.agents))))

    def refresh(self, team: TeamState, rows: np.ndarray) -> None:
        """Rows ``rows`` of the team changed: hash them again."""
        if len(rows):
            self.digests[rows] = row_digests(team.winning_bids, team.winners, np.asarray(rows))

    def sent(self, bids: np.ndarray) -> None:
        """The team's current rows became the snapshot whose y array is ``bids``."""
        key = id(bids)
        if key not in self.snapshots:
            self.snapshots[key] = (bids, self.digests.copy())
            while len(self.snapshots) > KEPT_SNAPSHOTS:
                del self.snapshots[next(iter(self.snapshots))]

    def of_snapshot(self, snapshot: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """The row hashes of a snapshot (hashed now if it is no longer kept)."""
        kept = self.snapshots.get(id(snapshot[0]))
        if kept is not None and kept[0] is snapshot[0]:
            return kept[1]
        rows = np.arange(snapshot[0].shape[0])
        return row_digests(snapshot[0], snapshot[1], rows)


@dataclass
class BulkArrivals(RowHashes):
    """The sync driver's reader of whole broadcasts, and the row hashes it compares.

    Attributes:
        take: the medium's function returning the broadcasts delivered since its last call.
        in_flight: the medium's count of broadcasts not yet handed out, where it tells.
        quiet: the quiet rounds put off (`QuietRounds`), if any.
        plain: the protocol reads only the states (`apply_broadcasts`); else it reads
            each delivery (stale evidence, relay pruning, overhearing, the tie-break),
            and the driver makes the deliveries' arrays of the broadcasts instead.
    """

    take: Callable[[], list[Broadcast]] | None = None
    in_flight: Callable[[], int] | None = None
    quiet: QuietRounds | None = None
    plain: bool = True

    @classmethod
    def start(
        cls, take: Callable[[], list[Broadcast]], team: TeamState, plain: bool = True
    ) -> BulkArrivals:
        """Hash every row of the team once."""
        rows = np.arange(len(team.agents))
        # The medium's count of broadcasts not yet handed out, where it tells.
        in_flight = getattr(getattr(take, "__self__", None), "broadcasts_in_flight", None)
        digests = row_digests(team.winning_bids, team.winners, rows)
        return cls(digests, take=take, in_flight=in_flight, plain=plain)

    def flush(self, team: TeamState) -> None:
        """Bring the team's timestamps up to date after quiet rounds (`QuietRounds`)."""
        quiet, self.quiet = self.quiet, None
        if quiet is not None:
            quiet.replay(team, self.digests)


def apply_broadcasts(
    team: TeamState, broadcasts: Sequence[Broadcast], bulk: BulkArrivals
) -> tuple[list[Sequence[DigestMessage]], np.ndarray]:
    """Consensus phase on a round's broadcasts, as `edcbba.sync.apply_arrived` on deliveries.

    Each receiver's full messages are applied in (sender, send time) order, the order
    `netsim.Radio.take_arrived` gives, each followed by the release of what it was
    outbid on if the message changed it. `apply_arrived`'s steps (every receiver's q-th
    message at once) interleave receivers that never read each other's rows, so one
    receiver after another is the same computation. A receiver changed earlier in the
    round is not compared by hash again (its hash is out of date; the table decides,
    to the same result): the caller re-hashes the rows that changed once the round's
    bundles are built (`BulkArrivals.refresh`). Table 1 as written: no tie-break.

    Returns:
        The digest beacons heard (`HeardDigests`); and per agent, whether its winning
        bids or winners differ from before the round.
    """
    n_agents = len(team.agents)
    digests, full = split_broadcasts(broadcasts)
    if not full:
        return digests, np.zeros(n_agents, dtype=bool)
    if bulk.quiet is not None and bulk.quiet.repeats(full, bulk, heard_digests=digests):
        return digests, np.zeros(n_agents, dtype=bool)
    delivered = list(full)
    # Per receiver, by sender then send time; ties keep delivery order: the messages in
    # (sender, send time) order (a stable sort), each receiver's pairs in that order.
    full.sort(key=lambda b: (b.sender, b.sent_s))
    sizes = np.fromiter((b.receivers.size for b in full), dtype=np.int64, count=len(full))
    receivers = np.concatenate([b.receivers for b in full]).astype(np.int64, copy=False)
    which = np.repeat(np.arange(len(full)), sizes)
    senders = np.repeat(np.fromiter((b.sender for b in full), np.int64, len(full)), sizes)
    arrivals_s = np.concatenate([b.arrivals_s for b in full])

    snapshots = [b.payload.snapshot for b in full]
    groups: dict[int, int] = {}
    group_of = np.fromiter((groups.setdefault(id(s[0]), len(groups)) for s in snapshots),
                           np.int64, len(full))  # fmt: skip
    distinct = [snapshots[n] for n in np.unique(group_of, return_index=True)[1].tolist()]
    pair_group = group_of[which]
    # Each message's sender row hash, in its snapshot: one gather per snapshot.
    sender_hash = np.empty((receivers.size, 2), dtype=np.uint64)
    for g, snapshot in enumerate(distinct):
        mine = pair_group == g if len(distinct) > 1 else slice(None)
        sender_hash[mine] = bulk.of_snapshot(snapshot)[senders[mine]]

    if _quiet_round(team, bulk, receivers, senders, arrivals_s, sender_hash, distinct, delivered):
        return digests, np.zeros(n_agents, dtype=bool)
    if bulk.quiet is not None:
        bulk.flush(team)
        # Sent after the last quiet round, from its out-of-date timestamps (no message
        # is ever in flight across a quiet round, so these are the only ones).
        for snapshot in distinct:
            snapshot[2][:] = team.timestamps
    moved = apply_round(
        team, receivers, senders, arrivals_s, bulk.digests, sender_hash, distinct, pair_group
    )
    return digests, moved


def split_broadcasts(broadcasts: Sequence[Broadcast]) -> tuple[HeardDigests, list[Broadcast]]:
    """The digest beacons heard (`HeardDigests`); the full messages, in their order."""
    beacons, full = [], []
    for b in broadcasts:
        if isinstance(b.payload, StateMessage):
            full.append(b)
        elif isinstance(b.payload, DigestMessage):
            beacons.append(b)
    return HeardDigests.of_broadcasts(beacons), full


def _quiet_round(
    team, bulk, receivers, senders, arrivals_s, sender_hash, distinct, delivered
) -> bool:
    """Is this a quiet round, whose timestamp merges `QuietRounds` may put off?

    Every message carries its receiver's own (y, z), so nothing but timestamps changes
    and nothing reads them; the messages are this round's only, none is in flight, and
    the same senders reach the same receivers as in the quiet rounds before, later.
    ``delivered``: the round's full messages in delivery order.
    """
    if bulk.in_flight is None or bulk.in_flight() or len(distinct) != 1:
        return False
    if not np.array_equal(bulk.digests[receivers], sender_hash):
        return False
    quiet = bulk.quiet
    if quiet is None:
        if not team.timestamps.max() < arrivals_s.min():
            return False
        quiet = bulk.quiet = QuietRounds.start(team, receivers, senders)
        quiet.remember(delivered, bulk)
    elif not quiet.continues(receivers, senders, arrivals_s):
        return False
    quiet.log(arrivals_s, len(team.agents))
    return True


@dataclass
class QuietRounds:
    """Quiet rounds whose timestamp merges were put off, and how to bring them back.

    In a quiet round every message equals its receiver's view, so Table 1 changes
    nothing and the round only merges timestamps, which nothing reads until a round is
    not quiet or the run ends. Replaying the last rounds is then enough: each timestamp
    s_im ends as the latest reception from m along a shortest path to i, when every
    round reaches the same receivers from the same senders, later than the round
    before; that needs the last d(m, i) rounds, and a timestamp that no path brings up
    to date is the largest held within the receiver's reach, which takes at most as
    many. So the last D + 1 rounds are replayed, D the longest finite path, from the
    timestamps before the first quiet round (all earlier than any reception since).

    Attributes:
        before: the team's timestamps before the first quiet round.
        receivers, senders: the rounds' (message, receiver) pairs, in message order.
        rounds: the receptions of the rounds, the last D + 1 once there are more than
            `KEPT_BEFORE_WINDOW`.
        latest_s: the last round's latest reception.
        windowed: whether `rounds` keeps only the last D + 1.
        pattern, hashes: the first quiet round's messages as `repeats` compares them
            (None where a sender sent two).
    """

    before: np.ndarray
    receivers: np.ndarray
    senders: np.ndarray
    rounds: deque
    latest_s: float = -np.inf

    windowed: bool = False
    pattern: dict[int, tuple[int, np.ndarray]] | None = None
    hashes: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def start(cls, team: TeamState, receivers: np.ndarray, senders: np.ndarray) -> QuietRounds:
        """From the first quiet round's pairs."""
        return cls(team.timestamps.copy(), receivers.copy(), senders.copy(), deque())

    def remember(self, delivered: Sequence[Broadcast], bulk: BulkArrivals) -> None:
        """Keep the first quiet round's messages as `repeats` compares them.

        Per sender (one message each), its place in sender order and its receiver
        array; the team's row hashes and the snapshot's.
        """
        if len({b.sender for b in delivered}) == len(delivered):
            by_sender = sorted(delivered, key=lambda b: b.sender)
            self.pattern = {b.sender: (n, b.receivers) for n, b in enumerate(by_sender)}
            snapshot = delivered[0].payload.snapshot
            self.hashes = (bulk.digests.copy(), bulk.of_snapshot(snapshot).copy())

    def repeats(
        self, full: Sequence[Broadcast], bulk: BulkArrivals, heard_digests: HeardDigests
    ) -> bool:
        """Is this round the first quiet round again, in O(N_a)? If so it is logged.

        As many messages, each from a sender of the first quiet round to the very same
        receiver array (the medium's read-only neighbour arrays, replaced, never
        written, when a link changes), with one snapshot, no digest heard and nothing
        in flight; the team's row hashes and the snapshot's are those of the first
        quiet round, so every message again carries its receiver's view; and every
        reception is later than the last round's. These are `_quiet_round`'s
        conditions, on the same pairs in the same (sender) order.
        """
        pattern = self.pattern
        if pattern is None or len(full) != len(pattern) or bulk.in_flight():
            return False
        if heard_digests:
            return False
        snapshot = full[0].payload.snapshot
        arrivals: list[np.ndarray | None] = [None] * len(full)
        for b in full:
            place, receivers = pattern.get(b.sender, (None, None))
            if b.receivers is not receivers or b.payload.snapshot is not snapshot:
                return False
            if arrivals[place] is not None:  # a second message from this sender
                return False
            arrivals[place] = b.arrivals_s
        team_hashes, snapshot_hashes = self.hashes
        if not (np.array_equal(bulk.digests, team_hashes)
                and np.array_equal(bulk.of_snapshot(snapshot), snapshot_hashes)):  # fmt: skip
            return False
        arrivals_s = np.concatenate(arrivals)
        if not arrivals_s.min() > self.latest_s:
            return False
        self.log(arrivals_s, bulk.digests.shape[0])
        return True

    def log(self, arrivals_s: np.ndarray, n_agents: int) -> None:
        """One more quiet round; past `KEPT_BEFORE_WINDOW`, only the last D + 1 are kept.

        A short stretch (under loss or motion the pairs change from round to round)
        is replayed whole, without searching the graph.
        """
        self.rounds.append(arrivals_s)
        self.latest_s = float(arrivals_s.max())
        if not self.windowed and len(self.rounds) > KEPT_BEFORE_WINDOW:
            longest = int(longest_hops(n_agents, self.senders, self.receivers))
            self.rounds = deque(self.rounds, maxlen=longest + 1)
            self.windowed = True

    def continues(self, receivers: np.ndarray, senders: np.ndarray, arrivals_s) -> bool:
        """The same pairs, every reception later than the round before's."""
        return (
            np.array_equal(receivers, self.receivers)
            and np.array_equal(senders, self.senders)
            and arrivals_s.min() > self.latest_s
        )

    def replay(self, team: TeamState, digests: np.ndarray) -> None:
        """The team's timestamps as the quiet rounds would have left them."""
        team.timestamps[:] = self.before
        same = digests[self.receivers]  # every message equal to its receiver's view
        groups = np.zeros(self.receivers.size, dtype=np.int64)
        for arrivals_s in self.rounds:
            snapshot = (team.winning_bids, team.winners, team.timestamps.copy())
            apply_round(team, self.receivers, self.senders, arrivals_s, digests, same,
                        [snapshot], groups)  # fmt: skip

"""The messages agents send: their payload objects, and the wire format that sizes them.

The medium carries payload objects by reference (`StateMessage`, `DigestMessage` in
sync mode; `AsyncState`, `AsyncDigest` in async mode); their sizes come from the
encodings below, so that a message's size is measured, not guessed.

Two kinds. A full message carries the sender's (y, z, s): a header (kind u8, sender u16, N_t u16,
N_a u16), then y as float64 per task, z as int16 per task (-1 for none), s as float64
per agent, little-endian. Its size grows with N_t and N_a and is reported per run.
A digest beacon carries a 64-bit hash of (y, z) and costs 11 bytes.
"""

from __future__ import annotations

import hashlib
import operator
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

_HEADER = struct.Struct("<BHHH")
KIND_FULL = 1


def encode_state(sender: int, bids: np.ndarray, winners: np.ndarray, stamps: np.ndarray) -> bytes:
    """Serialise a full state message."""
    header = _HEADER.pack(KIND_FULL, sender, bids.shape[0], stamps.shape[0])
    return b"".join(
        (
            header,
            bids.astype("<f8").tobytes(),
            winners.astype("<i2").tobytes(),
            stamps.astype("<f8").tobytes(),
        )
    )


def decode_state(data: bytes) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`encode_state`: ``(sender, bids, winners, stamps)``."""
    kind, sender, n_tasks, n_agents = _HEADER.unpack_from(data)
    if kind != KIND_FULL:
        raise ValueError(f"message kind {kind} is not a full state message")
    offset = _HEADER.size
    bids = np.frombuffer(data, "<f8", n_tasks, offset).astype(np.float64)
    offset += 8 * n_tasks
    winners = np.frombuffer(data, "<i2", n_tasks, offset).astype(np.int64)
    offset += 2 * n_tasks
    stamps = np.frombuffer(data, "<f8", n_agents, offset).astype(np.float64)
    return sender, bids, winners, stamps


def state_message_bytes(n_tasks: int, n_agents: int) -> int:
    """Size of a full state message, measured by encoding an empty one."""
    return len(
        encode_state(0, np.zeros(n_tasks), np.full(n_tasks, -1), np.zeros(n_agents))
    )


KIND_DIGEST = 2
_DIGEST = struct.Struct("<BHQ")


def state_digest(bids: np.ndarray, winners: np.ndarray) -> int:
    """A 64-bit hash of (y, z): equal for equal views, different otherwise (w.h.p.)."""
    h = hashlib.blake2b(digest_size=8)
    h.update(np.ascontiguousarray(bids, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(winners, dtype="<i2").tobytes())
    return int.from_bytes(h.digest(), "little")


def row_digests(bids: np.ndarray, winners: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """128-bit hashes of the (y, z) rows ``rows`` of the team's arrays: (len(rows), 2) uint64.

    Equal rows hash equal; two different rows collide with probability about 2^-128, so
    the consensus phase takes equal hashes for equal views
    (`edcbba.sync.apply_broadcasts`). The hash is `edcbba.core.row_hash.row_hashes`'.
    """
    # Imported here: numba's import is heavy, and only the sync consensus hashes rows.
    from edcbba.core.row_hash import row_hashes  # noqa: PLC0415

    return row_hashes(bids, winners, rows)


def encode_digest(sender: int, digest: int) -> bytes:
    """Serialise a digest beacon: kind u8, sender u16, the 64-bit hash."""
    return _DIGEST.pack(KIND_DIGEST, sender, digest)


def digest_message_bytes() -> int:
    """Size of a digest beacon, measured by encoding one."""
    return len(encode_digest(0, 0))


@dataclass(frozen=True)
class MessageSizes:
    """Bytes of each kind of message for a given team and task count."""

    full: int
    digest: int

    @classmethod
    def measure(cls, n_tasks: int, n_agents: int, with_neighbours: bool = False) -> MessageSizes:
        """Sizes measured from the encodings.

        ``with_neighbours`` appends the sender's neighbour set as a bitmap
        (ceil(N_a / 8) bytes) to each full message.
        """
        full = state_message_bytes(n_tasks, n_agents)
        if with_neighbours:
            full += len(np.packbits(np.zeros(n_agents, dtype=bool)).tobytes())
        return cls(full, digest_message_bytes())


# Payloads -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class StateMessage:
    """A full state message: row ``sender`` of the team's snapshot taken when it was sent.

    The snapshot arrays are never changed after the round that made them, so many
    messages can share them; the consensus phase then gathers a batch of messages with
    one index operation instead of stacking them one by one.

    Attributes:
        snapshot: (y, z, s) of the whole team when the message was sent.
        sender: the sending agent.
        round_index: the round it was sent in.
        neighbours: the sender's known neighbours (relay pruning), or None.
    """

    snapshot: tuple[np.ndarray, np.ndarray, np.ndarray]
    sender: int
    round_index: int
    neighbours: np.ndarray | None = None

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y_k, z_k, s_k) of the sender."""
        bids, winners, stamps = self.snapshot
        return bids[self.sender], winners[self.sender], stamps[self.sender]


@dataclass(frozen=True, slots=True)
class DigestMessage:
    """A digest beacon: the hash of the sender's (y, z) when it was sent."""

    sender: int
    digest: int
    round_index: int


@dataclass(frozen=True)
class HeardDigests:
    """A round's digest beacons as arrays, one entry per receiver that heard one.

    Attributes:
        receivers, senders: (B,) who heard whose beacon.
        digests: (B,) uint64, the beacon's `DigestMessage.digest`.
    """

    receivers: np.ndarray
    senders: np.ndarray
    digests: np.ndarray

    def __bool__(self) -> bool:
        """Was any beacon heard?"""
        return bool(self.receivers.size)

    @classmethod
    def of(cls, heard: Sequence[Sequence[DigestMessage]]) -> HeardDigests:
        """From each agent's beacons heard (agent i's at ``heard[i]``)."""
        beacons = [(i, m.sender, m.digest) for i, got in enumerate(heard) for m in got]
        if not beacons:
            return cls.none()
        receivers, senders, digests = zip(*beacons, strict=True)
        return cls(np.array(receivers, dtype=np.int64), np.array(senders, dtype=np.int64),
                   np.array(digests, dtype=np.uint64))  # fmt: skip

    @classmethod
    def of_broadcasts(cls, broadcasts: Sequence) -> HeardDigests:
        """From whole digest broadcasts (`netsim.Broadcast`, each with its receivers)."""
        if not broadcasts:
            return cls.none()
        sizes = np.fromiter((b.receivers.size for b in broadcasts), np.int64, len(broadcasts))
        senders = np.fromiter((b.sender for b in broadcasts), np.int64, len(broadcasts))
        digests = np.fromiter((b.payload.digest for b in broadcasts), np.uint64, len(broadcasts))
        receivers = np.concatenate([b.receivers for b in broadcasts]).astype(np.int64, copy=False)
        return cls(receivers, np.repeat(senders, sizes), np.repeat(digests, sizes))

    @classmethod
    def none(cls) -> HeardDigests:
        """No beacon heard."""
        empty = np.zeros(0, dtype=np.int64)
        return cls(empty, empty, np.zeros(0, dtype=np.uint64))


def stack_states(
    messages: Sequence[StateMessage],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y, z, s) of several full messages as (B, ...) arrays, one index per shared snapshot."""
    groups: dict[int, tuple[tuple, list[int], list[int]]] = {}
    for n, message in enumerate(messages):
        entry = groups.setdefault(id(message.snapshot), (message.snapshot, [], []))
        entry[1].append(n)
        entry[2].append(message.sender)
    if len(groups) == 1:
        snapshot, _, senders = next(iter(groups.values()))
        return snapshot[0][senders], snapshot[1][senders], snapshot[2][senders]
    first = messages[0].snapshot
    out = tuple(np.empty((len(messages), *a.shape[1:]), dtype=a.dtype) for a in first)
    for snapshot, positions, senders in groups.values():
        for n in range(3):
            out[n][positions] = snapshot[n][senders]
    return out  # type: ignore[return-value]


def snapshot_rows(messages: Sequence[StateMessage]):
    """Arrays holding every message's row, and where each message's row and snapshot are.

    Returns (y, z, s) arrays, each message's row in them, the distinct snapshots, the
    index of each message's, and its row in that snapshot (its sender). Messages of one
    snapshot read it as it is. Messages of several are set one above the other where
    that copies fewer rows than there are messages, and otherwise have their rows
    gathered (`stack_states`): either way no more is copied than the snapshots the
    messages keep alive.
    """
    count = len(messages)
    senders = np.fromiter(map(_SENDER, messages), dtype=np.int64, count=count)
    snapshots = list(map(_SNAPSHOT, messages))
    keys = list(map(id, snapshots))
    if keys.count(keys[0]) == count:
        return snapshots[0], senders, [snapshots[0]], np.zeros(count, dtype=np.int64), senders
    _, where, groups = np.unique(np.array(keys), return_index=True, return_inverse=True)
    groups = groups.reshape(-1)
    distinct = [snapshots[n] for n in where.tolist()]
    n_agents = distinct[0][0].shape[0]
    if len(distinct) * n_agents <= count:
        arrays = tuple(np.concatenate(parts) for parts in zip(*distinct, strict=True))
        return arrays, groups * n_agents + senders, distinct, groups, senders
    return stack_states(messages), np.arange(count), distinct, groups, senders


_SENDER = operator.attrgetter("sender")
_SNAPSHOT = operator.attrgetter("snapshot")
_ROUND = operator.attrgetter("round_index")


@dataclass(frozen=True)
class DeliveredStates:
    """A round's full messages as arrays, one entry per delivery, for the compiled loops.

    The entries go receiver by receiver (`of`) or broadcast by broadcast
    (`of_broadcasts`); either way each receiver's are in the order it applies them,
    which is all the loops read.

    Attributes:
        deliveries: the deliveries, receiver by receiver, each receiver's in order.
        receivers, senders: (B,) who received and who sent each one.
        received_s: (B,) arrival times.
        made_in: (B,) the round each message was built in.
        arrays: (y, z, s) holding each message's row, at ``rows`` (`snapshot_rows`).
        rows: (B,) the row of each message.
        snapshots: the distinct snapshots the messages were cut from.
        snapshot_of: (B,) the index in ``snapshots`` of each message's.
        row_in_snapshot: (B,) each message's row in its snapshot (its sender's).
        sources, source_of: read from whole broadcasts (`of_broadcasts`): the
            broadcasts, and the one each delivery is part of; ``deliveries`` is then
            empty (`carried` gives the broadcasts).
    """

    deliveries: list
    receivers: np.ndarray
    senders: np.ndarray
    received_s: np.ndarray
    made_in: np.ndarray
    arrays: tuple[np.ndarray, np.ndarray, np.ndarray]
    rows: np.ndarray
    snapshots: list
    snapshot_of: np.ndarray
    row_in_snapshot: np.ndarray
    sources: list | None = None
    source_of: np.ndarray | None = None

    def carried(self, pairs: np.ndarray) -> list:
        """The messages of deliveries ``pairs``, each with its ``sender`` and ``payload``.

        Each `netsim.Delivery`; or, where the round was read whole, the
        `netsim.Broadcast` each is part of.
        """
        if self.sources is None:
            return [self.deliveries[n] for n in pairs.tolist()]
        sources = self.sources
        return [sources[b] for b in self.source_of[pairs].tolist()]

    def sender_hashes(self, hashes) -> np.ndarray:
        """(B, 2): each message's row hash in its snapshot (`edcbba.sync_bulk.RowHashes`)."""
        rows = self.row_in_snapshot
        if len(self.snapshots) == 1:
            return hashes.of_snapshot(self.snapshots[0])[rows]
        out = np.empty((rows.shape[0], 2), dtype=np.uint64)
        for n, snapshot in enumerate(self.snapshots):
            mine = self.snapshot_of == n
            out[mine] = hashes.of_snapshot(snapshot)[rows[mine]]
        return out

    @classmethod
    def of(cls, full: Sequence[Sequence]) -> DeliveredStates | None:
        """From each receiver's deliveries of full messages; None if there are none."""
        deliveries = [d for got in full for d in got]
        if not deliveries:
            return None
        count = len(deliveries)
        # The deliveries' fields read in C (`netsim.Delivery` is a tuple: sender,
        # receiver, payload, size, sent_s, arrival_s).
        payloads = list(map(operator.itemgetter(2), deliveries))
        arrays, rows, snapshots, snapshot_of, row_in_snapshot = snapshot_rows(payloads)
        return cls(
            deliveries,
            np.fromiter(map(operator.itemgetter(1), deliveries), dtype=np.int64, count=count),
            np.fromiter(map(operator.itemgetter(0), deliveries), dtype=np.int64, count=count),
            np.fromiter(map(operator.itemgetter(5), deliveries), dtype=np.float64, count=count),
            np.fromiter(map(_ROUND, payloads), dtype=np.int64, count=count),
            arrays,
            rows,
            snapshots,
            snapshot_of,
            row_in_snapshot,
        )

    @classmethod
    def of_broadcasts(cls, full: Sequence) -> DeliveredStates | None:
        """From a round's whole broadcasts of full messages; None if there are none.

        ``full``: `netsim.Broadcast` records, in the order delivered. Each receiver's
        deliveries in (sender, send time) order, ties in the order delivered, as
        `netsim.Radio.take_arrived` hands a receiver its own: the same deliveries,
        receiver by receiver in the same order, as `of` on the radios'.
        """
        if not full:
            return None
        full = sorted(full, key=_SENDER_SENT)  # stable
        count = len(full)
        payloads = list(map(_PAYLOAD, full))
        arrays, rows, snapshots, snapshot_of, _ = snapshot_rows(payloads)
        sizes = np.fromiter((b.receivers.size for b in full), dtype=np.int64, count=count)
        source_of = np.repeat(np.arange(count), sizes)
        senders = np.fromiter(map(_SENDER, full), dtype=np.int64, count=count)[source_of]
        made_in = np.fromiter(map(_ROUND, payloads), dtype=np.int64, count=count)
        return cls(
            [],
            np.concatenate([b.receivers for b in full]).astype(np.int64, copy=False),
            senders,
            np.concatenate([b.arrivals_s for b in full]),
            made_in[source_of],
            arrays,
            rows[source_of],
            snapshots,
            snapshot_of[source_of],
            senders,
            full,
            source_of,
        )


_PAYLOAD = operator.attrgetter("payload")
_SENDER_SENT = operator.attrgetter("sender", "sent_s")


@dataclass(frozen=True, slots=True)
class AsyncState:
    """A full state message in async mode: (y, z, t) of the sender when it sent."""

    sender: int
    bids: np.ndarray
    winners: np.ndarray
    times: np.ndarray
    sent_s: float


@dataclass(frozen=True, slots=True)
class AsyncDigest:
    """A digest beacon in async mode."""

    sender: int
    digest: int
    sent_s: float

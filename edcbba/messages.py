"""The wire format of a CBBA state message, so that its size is measured, not guessed.

Two kinds. A full message carries the sender's (y, z, s): a header (kind u8, sender u16, N_t u16,
N_a u16), then y as float64 per task, z as int16 per task (-1 for none), s as float64
per agent, little-endian. Its size grows with N_t and N_a and is reported per run.
A digest beacon carries a 64-bit hash of (y, z) and costs 11 bytes.
"""

from __future__ import annotations

import hashlib
import struct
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


def encode_digest(sender: int, digest: int) -> bytes:
    """Serialise a digest beacon: kind u8, sender u16, the 64-bit hash."""
    return _DIGEST.pack(KIND_DIGEST, sender, digest)


def decode_digest(data: bytes) -> tuple[int, int]:
    """Inverse of :func:`encode_digest`: ``(sender, digest)``."""
    kind, sender, digest = _DIGEST.unpack(data)
    if kind != KIND_DIGEST:
        raise ValueError(f"message kind {kind} is not a digest")
    return sender, digest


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

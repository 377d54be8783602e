"""The wire format of a CBBA state message, so that its size is measured, not guessed.

A full message carries the sender's (y, z, s): a header (kind u8, sender u16, N_t u16,
N_a u16), then y as float64 per task, z as int16 per task (-1 for none), s as float64
per agent, little-endian. Its size grows with N_t and N_a and is reported per run.
"""

from __future__ import annotations

import struct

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

"""Frame traces of a run: the medium's per-frame records with edcbba's payload kind.

netsim never looks inside a payload, so the trace's ``kind`` column (``full`` or
``digest``) is added here: the `netsim.trace.FrameTrace` a traced run is built with
calls `payload_kind` on each frame's payload and keeps the answer, not the payload (a
full sync message holds a reference to the whole team's snapshot). For a pcap, the run
is simulated again with `payload_bytes` as the callback, which keeps each frame's wire
encoding instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from edcbba.messages import (
    AsyncDigest,
    AsyncState,
    DigestMessage,
    StateMessage,
    encode_digest,
    encode_state,
)
from netsim.trace import OUTCOMES, FrameTrace

__all__ = ["KINDS", "frame_rows", "payload_bytes", "payload_kind", "run_trace"]

#: The trace kind of each payload type.
KINDS: dict[type, str] = {
    StateMessage: "full",
    AsyncState: "full",
    DigestMessage: "digest",
    AsyncDigest: "digest",
}


def payload_kind(payload: object) -> str:
    """``full`` or ``digest`` for an agent's payload (its type name for anything else)."""
    return KINDS.get(type(payload)) or type(payload).__name__


def payload_bytes(payload: object) -> tuple[str, bytes]:
    """The kind and the wire encoding of a payload (`edcbba.messages`).

    A full sync message that carries its sender's neighbour set (relay pruning) has the
    set appended as a bitmap, as its size counts it.

    Raises:
        TypeError: For a payload that is not one of the agents' messages.
    """
    if isinstance(payload, StateMessage):
        data = encode_state(payload.sender, *payload.arrays())
        if payload.neighbours is not None:
            data += np.packbits(np.asarray(payload.neighbours, dtype=bool)).tobytes()
        return "full", data
    if isinstance(payload, AsyncState):
        return "full", encode_state(payload.sender, payload.bids, payload.winners, payload.times)
    if isinstance(payload, DigestMessage | AsyncDigest):
        return "digest", encode_digest(payload.sender, payload.digest)
    raise TypeError(f"no wire encoding for a {type(payload).__name__} payload")


def run_trace(n_agents: int) -> FrameTrace:
    """The observer of a traced run: every frame, with its payload's kind."""
    return FrameTrace(n_agents, describe=payload_kind)


def frame_rows(run_id: str, trace: FrameTrace) -> list[tuple[Any, ...]]:
    """The run's rows of ``frames.parquet``, in `edcbba.schema` column order.

    One row per frame and receiver other than the sender, in frame order then receiver
    order; ``outcome`` named as in `netsim.trace.OUTCOMES`.
    """
    frames = trace.frames()
    kinds = trace.info()
    # One tuple of a frame's values, shared by its rows: a row adds only its receiver
    # and outcome (small ints and interned names), not new number objects.
    prefix = list(
        zip(
            frames["frame"].tolist(),
            frames["message"].tolist(),
            frames["t_start_s"].tolist(),
            frames["t_end_s"].tolist(),
            frames["sender"].tolist(),
            kinds,
            frames["bytes"].tolist(),
            strict=True,
        )
    )
    outcomes = trace.outcomes()
    rows = []
    for values in prefix:
        frame, sender = values[0], values[4]
        codes = outcomes[frame].tolist()
        rows += [
            (run_id, *values, receiver, OUTCOMES[code])
            for receiver, code in enumerate(codes)
            if receiver != sender
        ]
    return rows

"""Frame observers: what happened to every frame at every node, kept only when asked.

The medium is built with one observer (`NoTrace`, which does nothing, unless another is
given) and the transmitters call it at three points: a frame starts (`frame`), a frame's
outcome at every node is known (`settled`, `settled_direct`), a message is finished
(`finished`). Nothing in the medium asks whether it is traced: with `NoTrace` a frame
costs three method calls that return at once. An observer never draws random numbers
and never schedules an event, so a traced run is the run untraced, bit for bit.

`FrameTrace` keeps, per frame, its sender, times, on-air size, what a ``describe``
callback makes of the payload (the payload itself is not kept) and one outcome code per
node, and gives them back (`FrameTrace.records`) as columns with one row per frame and
receiver other than the sender. The outcome is the frame's fate at that receiver:
``delivered`` (received) or the reason it was dropped (the codes of `netsim.radio`),
or ``unfinished``: the frame's message had not finished when the records were taken (a
frame on the air, a later fragment still to go, deliveries still propagating to that
receiver) or never will (the MAC gave up on a later fragment). Messages that never went
on the air (superseded, MAC give-up before the first frame) have no frame and no row.

How the rows relate to `netsim.radio.ChannelCounters`, exactly, at any instant:

- the number of distinct frames is ``frames``;
- the message outcome of a (message, receiver) pair is ``unfinished`` if one of its
  frames' rows is, else the first non-``delivered`` outcome in frame order, else
  ``delivered``. Counting the pairs by message outcome gives ``receptions`` and every
  ``drops_*`` counter. Without fragmentation a message is one frame, so the rows
  themselves count to the counters.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from netsim.radio import LOSS, N_REASONS, OK, RANGE

if TYPE_CHECKING:
    import simpy

__all__ = ["OUTCOMES", "UNFINISHED", "FrameTrace", "NoTrace", "Observer"]

#: A frame whose message had not finished (see the module docstring).
UNFINISHED = N_REASONS
#: Outcome names by code: `netsim.radio`'s reason codes, then ``unfinished``.
OUTCOMES = (
    "delivered",
    "range",
    "sensitivity",
    "half_duplex",
    "collision",
    "sinr",
    "loss",
    "unfinished",
)

# A message's state in a trace: frames still to come or on the air; every frame ended
# with deliveries still propagating; done (deliveries made, or none to make).
_SENDING, _FINISHED, _DELIVERED = range(3)


class NoTrace:
    """The do-nothing observer every untraced medium calls."""

    __slots__ = ()

    def frame(
        self,
        sender: int,
        first: bool,
        start_s: float,
        airtime_s: float,
        frame_bytes: int,
        payload: object,
    ) -> int:
        """A frame starts; returns its index in the run (0 here: nothing is kept).

        Args:
            sender: Transmitting node.
            first: The frame is its message's first.
            start_s: Start time.
            airtime_s: Its airtime.
            frame_bytes: On-air size, header included.
            payload: The message's opaque payload.
        """
        return 0

    def settled(self, index: int, ok: np.ndarray, status: np.ndarray) -> None:
        """A frame's outcome is known: `ok` per node, reason codes in `status` elsewhere."""

    def settled_direct(self, index: int, neighbours: np.ndarray, kept: np.ndarray) -> None:
        """Default level: in-range `neighbours` (ids), of which `kept` survived the loss."""

    def finished(self, index: int, delivery: simpy.Event | None) -> None:
        """The message of frame `index` is finished; `delivery` carries its deliveries."""


Observer = NoTrace
"""The observer interface (`NoTrace` is its do-nothing implementation)."""


class FrameTrace(NoTrace):
    """An observer that keeps every frame's outcome at every node.

    Args:
        n_nodes: Number of nodes of the medium.
        describe: Called once per frame, at its start, with the payload; its result is
            kept (the payload is not). Default: the payload's type name.

    Attributes:
        n_nodes: Number of nodes.
    """

    __slots__ = (
        "_bytes",
        "_current",
        "_end",
        "_info",
        "_message",
        "_messages",
        "_sender",
        "_start",
        "_state",
        "_status",
        "describe",
        "n_nodes",
    )

    def __init__(self, n_nodes: int, describe: Callable[[object], object] | None = None) -> None:
        self.n_nodes = int(n_nodes)
        self.describe = describe if describe is not None else _type_name
        self._sender: list[int] = []
        self._start: list[float] = []
        self._end: list[float] = []
        self._bytes: list[int] = []
        self._info: list[object] = []
        self._message: list[int] = []
        self._status: list[np.ndarray | None] = []
        self._messages: list[list[int]] = []  # frame indices of each message
        self._state: list[int] = []  # per message: _SENDING, _FINISHED or _DELIVERED
        self._current = [-1] * self.n_nodes  # per sender: its message being sent

    def frame(  # noqa: D102 - documented on NoTrace
        self,
        sender: int,
        first: bool,
        start_s: float,
        airtime_s: float,
        frame_bytes: int,
        payload: object,
    ) -> int:
        index = len(self._sender)
        if first:
            self._current[sender] = len(self._messages)
            self._messages.append([])
            self._state.append(_SENDING)
        message = self._current[sender]
        self._messages[message].append(index)
        self._message.append(message)
        self._sender.append(sender)
        self._start.append(start_s)
        self._end.append(start_s + airtime_s)
        self._bytes.append(frame_bytes)
        self._info.append(self.describe(payload))
        self._status.append(None)
        return index

    def settled(self, index: int, ok: np.ndarray, status: np.ndarray) -> None:  # noqa: D102
        # A copy: the transmitter keeps updating the first frame's status array.
        self._status[index] = np.where(ok, OK, status).astype(np.int8)

    def settled_direct(  # noqa: D102
        self, index: int, neighbours: np.ndarray, kept: np.ndarray
    ) -> None:
        status = np.full(self.n_nodes, RANGE, dtype=np.int8)
        status[neighbours] = LOSS
        status[kept] = OK
        self._status[index] = status

    def finished(self, index: int, delivery: simpy.Event | None) -> None:  # noqa: D102
        message = self._message[index]
        if delivery is None:
            self._state[message] = _DELIVERED
        else:
            self._state[message] = _FINISHED
            delivery.callbacks.append(lambda _event: self._delivered(message))

    def _delivered(self, message: int) -> None:
        self._state[message] = _DELIVERED

    def __len__(self) -> int:
        """The number of frames that started."""
        return len(self._sender)

    def info(self) -> list[object]:
        """What `describe` made of each frame's payload, by frame index."""
        return list(self._info)

    def outcomes(self) -> np.ndarray:
        """The ``(frames, n_nodes)`` outcome codes now (the sender's own column included)."""
        out = np.full((len(self._sender), self.n_nodes), UNFINISHED, dtype=np.int8)
        for message, frames in enumerate(self._messages):
            state = self._state[message]
            if state == _SENDING:
                continue
            rows = np.array([self._status[f] for f in frames])
            if state == _FINISHED:
                # Deliveries still propagating: the receivers of every frame wait.
                waiting = np.all(rows == OK, axis=0)
                rows[:, waiting] = UNFINISHED
            out[frames] = rows
        return out

    def frames(self) -> dict[str, np.ndarray]:
        """One row per frame, in start order: its columns (see `records`) as numpy arrays."""
        return {
            "frame": np.arange(len(self._sender), dtype=np.int64),
            "message": np.asarray(self._message, dtype=np.int64),
            "t_start_s": np.asarray(self._start, dtype=np.float64),
            "t_end_s": np.asarray(self._end, dtype=np.float64),
            "sender": np.asarray(self._sender, dtype=np.int64),
            "bytes": np.asarray(self._bytes, dtype=np.int64),
        }

    def records(self) -> dict[str, np.ndarray]:
        """One row per frame and receiver other than the sender, frame by frame.

        Returns:
            Columns ``frame``, ``message``, ``t_start_s``, ``t_end_s``, ``sender``,
            ``bytes``, ``receiver``, ``outcome`` (a code; `OUTCOMES` names it), as
            numpy arrays of one length.
        """
        per_frame = self.frames()
        sender = per_frame["sender"]
        others = np.arange(self.n_nodes)[None, :] != sender[:, None]
        frame = np.broadcast_to(per_frame["frame"][:, None], others.shape)[others]
        receiver = np.broadcast_to(np.arange(self.n_nodes)[None, :], others.shape)[others]
        columns = {name: values[frame] for name, values in per_frame.items()}
        columns["receiver"] = receiver
        columns["outcome"] = self.outcomes()[others]
        return columns


def _type_name(payload: object) -> str:
    return type(payload).__name__

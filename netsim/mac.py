"""Medium access before each frame: none, jitter, 802.11 broadcast DCF, 802.15.4 CSMA-CA.

`Mac` runs the access loop and carrier sense; each variant fills in its hooks:
`Mac._access` (start access for a node's next frame), and optionally `Mac._on_busy`
and `Mac._on_idle` (what the variant does when the medium turns busy or idle at some
nodes). When access succeeds the MAC calls the transmitter's ``start`` callback; when
it gives up (802.15.4), ``give_up``.

Timers are SimPy timeouts tagged with a per-node generation number: starting a new
timer for a node invalidates its older ones, which then do nothing when they fire.
The 802.11 DCF, whose backoffs are mostly frozen before they end, keeps its own
(`Dcf`): one SimPy event for the earliest, in the place its own timeout would have had.
Its carrier sense, run at every node a frame reaches, is a compiled loop.

Variants are registered by name in `MACS`; `MAC_KINDS` is the tuple of names the
configuration accepts.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numba
import numpy as np
import simpy
from simpy.core import NORMAL

if TYPE_CHECKING:
    from netsim.config import MacConfig

__all__ = ["MACS", "MAC_KINDS", "Csma802154", "Dcf", "DcfPostBackoff", "Jitter", "Mac", "NoMac"]


class Mac:
    """Base of the MACs: per-node carrier sense and the timer loop.

    Args:
        env: The SimPy environment.
        config: MAC parameters.
        rngs: One stream per node (jitter, backoff draws).
        start: Called with a node id when that node may start its frame.
        give_up: Called with a node id when that node's MAC drops the message.

    Attributes:
        n_sensed: Per node, number of detectable signals on the air there.
        idle_since: Per node, time at which the medium last turned idle there.
    """

    def __init__(
        self,
        env: simpy.Environment,
        config: MacConfig,
        rngs: Sequence[np.random.Generator],
        start: Callable[[int], None],
        give_up: Callable[[int], None],
    ) -> None:
        n = len(rngs)
        self.env = env
        self.config = config
        self._rngs = rngs
        self._start = start
        self._give_up = give_up
        self._gen = [0] * n
        self.n_sensed = np.zeros(n, dtype=np.int32)
        self.idle_since = np.zeros(n)

    def begin(self, node: int, first_frame: bool) -> None:
        """Start medium access for `node`'s next frame (`first_frame`: of its message)."""
        self._access(node, first_frame)

    def frame_ended(self, node: int, frame_bytes: int) -> None:
        """`node`'s frame of `frame_bytes` (header included) has left the air."""

    def sense_on(self, detect: np.ndarray) -> None:
        """A signal detectable at the nodes of mask `detect` is now on the air."""
        newly_busy = detect & (self.n_sensed == 0)
        self.n_sensed[detect] += 1
        self._on_busy(detect, newly_busy)

    def sense_off(self, detect: np.ndarray) -> None:
        """The signal detectable at the nodes of mask `detect` has ended."""
        self.n_sensed[detect] -= 1
        now_idle = detect & (self.n_sensed == 0)
        self.idle_since[now_idle] = self.env.now
        self._on_idle(now_idle)

    # Hooks -----------------------------------------------------------------------

    def _access(self, node: int, first_frame: bool) -> None:
        raise NotImplementedError

    def _on_busy(self, detect: np.ndarray, newly_busy: np.ndarray) -> None:
        pass

    def _on_idle(self, now_idle: np.ndarray) -> None:
        pass

    # Timers ----------------------------------------------------------------------

    def _after(self, delay_s: float, callback: Callable[[int, int], None], node: int) -> None:
        """Call ``callback(node, gen)`` after `delay_s`; invalidates `node`'s older timers."""
        self._gen[node] += 1
        gen = self._gen[node]
        event = self.env.timeout(delay_s)
        event.callbacks.append(lambda _event: callback(node, gen))

    def _granted(self, node: int, gen: int) -> None:
        if self._gen[node] == gen:
            self._start(node)


class NoMac(Mac):
    """Send at once.

    A zero-delay timer all the same, so a frame never starts inside another frame's
    end handler (all ends at an instant are processed before any start).
    """

    def _access(self, node: int, first_frame: bool) -> None:
        self._after(0.0, self._granted, node)


class Jitter(Mac):
    """Uniform delay in ``[0, jitter_s]`` before a message's first frame."""

    def _access(self, node: int, first_frame: bool) -> None:
        delay = 0.0
        if first_frame:
            delay = float(self._rngs[node].random()) * self.config.jitter_s
        self._after(delay, self._granted, node)


class Dcf(Mac):
    """802.11 broadcast DCF: DIFS idle, then ``U{0..cw_min}`` idle slots.

    The slot counter is frozen while the medium is busy and resumed after a new
    DIFS of idle medium; no ACK, no retry, no EIFS, and the window never doubles.

    Every backoff timer takes its event id from the environment's counter when it is
    set, as a timeout would, and is put in SimPy's queue under that time and id. The
    timers are kept here, most of them being frozen by the next frame before they end,
    and only the first still running is queued whenever it comes before every queued
    one. So every backoff ends at the place in SimPy's order its own timeout would have
    had, ties in the same slot included. The per-node state is in arrays, and carrier
    sense, the freezing and resuming of backoffs and the search for the first kept
    timer are compiled loops.
    """

    #: True: every timer in SimPy's queue from when it is set, as one SimPy timeout per
    #: timer had it; the tests hold the default to it.
    reference = False

    def __init__(
        self,
        env: simpy.Environment,
        config: MacConfig,
        rngs: Sequence[np.random.Generator],
        start: Callable[[int], None],
        give_up: Callable[[int], None],
    ) -> None:
        super().__init__(env, config, rngs, start, give_up)
        n = len(rngs)
        self._backoff_left = np.zeros(n, dtype=np.int64)
        self._access_start = np.zeros(n)
        self._jitter = config.access_jitter_s
        self._pending_begin = [0] * n
        self._counting = np.zeros(n, dtype=bool)  # backoff running: its timer is live
        self._waiting = np.zeros(n, dtype=bool)  # access frozen, waits for idle
        # Per node, the time and SimPy event id of its live timer (id -1: none), and
        # whether that timer is kept here rather than in SimPy's queue; the timers in
        # SimPy's queue as a heap of (time, id, node), dead ones included.
        self._timer_s = np.zeros(n)
        self._timer_eid = np.full(n, -1, dtype=np.int64)
        self._kept = np.zeros(n, dtype=bool)
        self._queued: list[tuple[float, int, int]] = []
        self._nodes = np.zeros(n, dtype=np.int64)  # the nodes carrier sense changed

    def begin(self, node: int, first_frame: bool) -> None:
        """Start access for `node`'s next frame, after its send jitter if it has one."""
        if self._jitter > 0.0 and first_frame:
            delay = float(self._rngs[node].random()) * self._jitter
            self._pending_begin[node] += 1
            mark = self._pending_begin[node]
            event = self.env.timeout(delay)
            event.callbacks.append(lambda _e: self._after_jitter(node, mark))
            return
        self._access(node, first_frame)

    def _after_jitter(self, node: int, mark: int) -> None:
        # A newer message replaced this one during its jitter: only the newest goes on.
        if self._pending_begin[node] == mark:
            self._access(node, True)

    def _access(self, node: int, first_frame: bool) -> None:
        self._backoff_left[node] = int(self._rngs[node].integers(0, self.config.cw_min + 1))
        if self.n_sensed[node] == 0:
            now = self.env.now
            self._count(node, max(now, float(self.idle_since[node]) + self.config.difs_s))
        else:
            self._waiting[node] = True

    def _count(self, node: int, start_s: float) -> None:
        """Count the remaining backoff slots from `start_s` (medium idle)."""
        self._access_start[node] = start_s
        self._counting[node] = True
        self._waiting[node] = False
        env = self.env
        now = env.now
        delay = start_s + int(self._backoff_left[node]) * self.config.slot_s - now
        eid = next(env._eid)
        self._timer_eid[node] = eid
        self._timer_s[node] = now + delay  # SimPy's sum for a timeout of `delay`
        if self.reference:
            self._kept[node] = False
            self._queue((now + delay, eid, node))
        else:
            self._kept[node] = True
            self._queue_first()

    def _count_all(self, nodes: np.ndarray, start_s: float) -> None:
        """`_count` of each of `nodes` (ascending) in turn, from one `start_s`.

        Their timers are kept, and only the first is queued, if it comes before every
        queued one.
        """
        if self.reference:
            for node in nodes.tolist():
                self._count(node, start_s)
            return
        env = self.env
        count = nodes.shape[0]
        # The ids these timeouts, set in this order, would take.
        eid = next(itertools.islice(env._eid, count - 1, None)) - count
        _resume(nodes, start_s, env.now, self.config.slot_s, eid, self._backoff_left,
                self._access_start, self._timer_s, self._timer_eid, self._kept,
                self._counting, self._waiting)  # fmt: skip
        self._queue_first()

    def _queue(self, timer: tuple[float, int, int]) -> None:
        """Put `timer` (time, event id, node) in SimPy's queue under its time and id."""
        event = simpy.Event(self.env)
        event._ok = True
        event._value = None
        event.callbacks.append(self._fire)
        heapq.heappush(self.env._queue, (timer[0], NORMAL, timer[1], event))
        heapq.heappush(self._queued, timer)

    def _queue_first(self) -> None:
        """Queue the first kept timer, if it comes before every queued one."""
        queued = self._queued
        before_s, before_eid = (queued[0][0], queued[0][1]) if queued else (math.inf, 0)
        node = _first_kept(self._timer_s, self._timer_eid, self._kept, before_s, before_eid)
        if node >= 0:
            self._queue((float(self._timer_s[node]), int(self._timer_eid[node]), node))

    def _fire(self, _event: simpy.Event) -> None:
        # SimPy processes the queued timers in (time, id) order, and a kept timer comes
        # after a queued one: the first live timer is this one, if it is live.
        _, eid, node = heapq.heappop(self._queued)
        if self._timer_eid[node] == eid:
            self._timer_eid[node] = -1
            self._counting[node] = False
            self._done(node)
        # (Otherwise its node was frozen or counts again.)
        self._queue_first()

    def _done(self, node: int) -> None:
        """`node`'s backoff has ended."""
        self._start(node)

    def sense_on(self, detect: np.ndarray) -> None:
        """`Mac.sense_on`; the nodes it turns busy whose backoff runs freeze it."""
        _sense_on(self.n_sensed, detect, self.env.now, self.config.slot_s, self._counting,
                  self._waiting, self._backoff_left, self._access_start, self._timer_eid,
                  self._kept)  # fmt: skip

    def sense_off(self, detect: np.ndarray) -> None:
        """`Mac.sense_off`; the nodes it turns idle whose access waits resume it."""
        now = self.env.now
        count = _sense_off(self.n_sensed, self.idle_since, now, detect, self._waiting, self._nodes)
        if count:
            self._count_all(self._nodes[:count], now + self.config.difs_s)


@numba.njit(cache=True, nogil=True)
def _sense_on(n_sensed, detect, now, slot, counting, waiting, left, access_start, timer_eid,
              kept):  # fmt: skip
    """Count a signal on at `detect`; the nodes it turns busy that were counting freeze."""
    for i in range(detect.shape[0]):
        if detect[i]:
            if n_sensed[i] == 0 and counting[i]:
                if now > access_start[i]:
                    # Slots that ended idle (a boundary exactly at `now` counts: the busy
                    # signal is sensed after decisions due at this instant).
                    elapsed = np.int64(math.floor((now - access_start[i]) / slot + 1e-6))
                    left[i] = max(left[i] - elapsed, 0)
                timer_eid[i] = -1
                kept[i] = False
                counting[i] = False
                waiting[i] = True
            n_sensed[i] += 1


@numba.njit(cache=True, nogil=True)
def _resume(nodes, start_s, now, slot, eid, left, access_start, timer_s, timer_eid, kept,
            counting, waiting):  # fmt: skip
    """Set the timers of `nodes`, in turn, counting from `start_s`; they are kept."""
    for node in nodes:
        eid += 1
        access_start[node] = start_s
        timer_eid[node] = eid
        timer_s[node] = now + (start_s + left[node] * slot - now)
        kept[node] = True
        counting[node] = True
        waiting[node] = False


@numba.njit(cache=True, nogil=True)
def _first_kept(timer_s, timer_eid, kept, before_s, before_eid):
    """The first kept timer's node, no longer kept, if it comes before the queued one.

    Timers in (time, id) order; the first queued one is (`before_s`, `before_eid`).
    Returns -1 if no kept timer comes before it.
    """
    best = -1
    for i in range(kept.shape[0]):
        if kept[i] and (
            best < 0
            or timer_s[i] < timer_s[best]
            or (timer_s[i] == timer_s[best] and timer_eid[i] < timer_eid[best])
        ):
            best = i
    if best < 0:
        return -1
    if timer_s[best] < before_s or (timer_s[best] == before_s and timer_eid[best] < before_eid):
        kept[best] = False
        return best
    return -1


@numba.njit(cache=True, nogil=True)
def _sense_off(n_sensed, idle_since, now, detect, waiting, out):
    """Count a signal off at `detect`; the nodes it turns idle that were waiting go into `out`.

    Their ids ascending; returns how many.
    """
    count = 0
    for i in range(detect.shape[0]):
        if detect[i]:
            n_sensed[i] -= 1
            if n_sensed[i] == 0:
                idle_since[i] = now
                if waiting[i]:
                    out[count] = i
                    count += 1
    return count


class DcfPostBackoff(Dcf):
    """802.11 DCF with the post-backoff of ns-3's Txop (IEEE 802.11-2016 10.3.4.3).

    Each node holds a backoff that counts down whenever its medium is idle, with or
    without a frame to send: one drawn at the start, and a new one when its own frame
    leaves the air. A frame that arrives with the backoff already spent goes out a
    DIFS after the medium turned idle, at once if it has been idle that long; so nodes
    whose traffic starts at the same instant after an idle period transmit together,
    as they do in ns-3. A frame that arrives while the medium is busy and no backoff is
    pending draws one.
    """

    def __init__(self, env, config, rngs, start, give_up) -> None:
        super().__init__(env, config, rngs, start, give_up)
        n = len(rngs)
        self._has_frame = np.zeros(n, dtype=bool)
        for node in range(n):
            self._backoff_left[node] = self._draw(node)
            self._count(node, config.difs_s)

    def _draw(self, node: int) -> int:
        return int(self._rngs[node].integers(0, self.config.cw_min + 1))

    def _access(self, node: int, first_frame: bool) -> None:
        self._has_frame[node] = True
        if self._counting[node] or self._waiting[node]:
            return  # the pending backoff sends it when it ends
        if self.n_sensed[node] == 0:
            self._count(node, max(self.env.now, self.idle_since[node] + self.config.difs_s))
        else:
            self._backoff_left[node] = self._draw(node)
            self._waiting[node] = True

    def _done(self, node: int) -> None:
        self._backoff_left[node] = 0
        if self._has_frame[node]:
            self._has_frame[node] = False
            self._start(node)

    def frame_ended(self, node: int, frame_bytes: int) -> None:
        """The node's frame left the air: draw the post-backoff and count it when idle."""
        self._backoff_left[node] = self._draw(node)
        if self.n_sensed[node] == 0:
            self._count(node, self.env.now + self.config.difs_s)
        else:
            self._waiting[node] = True


class Csma802154(Mac):
    """IEEE 802.15.4 unslotted CSMA-CA.

    After the node's last frame, wait its interframe spacing (``sifs_s`` after a frame
    of at most ``max_sifs_frame_bytes``, ``lifs_s`` after a longer one; ns-3 3.37 applies
    it after broadcast frames too). Then wait ``U{0..2^BE - 1}`` backoff periods, then
    a CCA of ``cca_s``: busy if a detectable signal is on the air at any time in the
    window (``cca_samples: window``), or, as ns-3's LrWpanPhy, if one is on the air at
    its end or starts during it (``starts_and_end``). Clear: transmit after the
    turnaround. Busy: ``NB += 1``, ``BE = min(BE + 1, max_be)``, and with
    ``NB > max_backoffs`` the message is dropped.
    """

    def __init__(
        self,
        env: simpy.Environment,
        config: MacConfig,
        rngs: Sequence[np.random.Generator],
        start: Callable[[int], None],
        give_up: Callable[[int], None],
    ) -> None:
        super().__init__(env, config, rngs, start, give_up)
        n = len(rngs)
        self._nb = [0] * n
        self._be = [0] * n
        self._in_cca = np.zeros(n, dtype=bool)
        self._cca_busy = np.zeros(n, dtype=bool)
        self._ifs_end_s = [0.0] * n

    def frame_ended(self, node: int, frame_bytes: int) -> None:  # noqa: D102
        config = self.config
        ifs = config.sifs_s if frame_bytes <= config.max_sifs_frame_bytes else config.lifs_s
        self._ifs_end_s[node] = self.env.now + ifs

    def _access(self, node: int, first_frame: bool) -> None:
        self._nb[node] = 0
        self._be[node] = self.config.min_be
        wait = self._ifs_end_s[node] - self.env.now
        if wait > 0.0:
            self._after(wait, self._after_ifs, node)
        else:
            self._delay(node)

    def _after_ifs(self, node: int, gen: int) -> None:
        if self._gen[node] == gen:
            self._delay(node)

    def _delay(self, node: int) -> None:
        periods = int(self._rngs[node].integers(0, 1 << self._be[node]))
        self._after(periods * self.config.backoff_unit_s, self._cca, node)

    def _cca(self, node: int, gen: int) -> None:
        if self._gen[node] != gen:
            return
        self._in_cca[node] = True
        # ns-3 samples the power when signals start during the CCA and at its end.
        window = self.config.cca_samples == "window"
        self._cca_busy[node] = window and self.n_sensed[node] > 0
        self._after(self.config.cca_s, self._cca_end, node)

    def _cca_end(self, node: int, gen: int) -> None:
        if self._gen[node] != gen:
            return
        self._in_cca[node] = False
        if self.n_sensed[node] > 0:
            self._cca_busy[node] = True
        if not self._cca_busy[node]:
            self._after(self.config.turnaround_s, self._granted, node)
            return
        self._nb[node] += 1
        self._be[node] = min(self._be[node] + 1, self.config.max_be)
        if self._nb[node] > self.config.max_backoffs:
            # NB > macMaxCSMABackoffs: channel access failure.
            self._give_up(node)
        else:
            self._delay(node)

    def _on_busy(self, detect: np.ndarray, newly_busy: np.ndarray) -> None:
        self._cca_busy |= detect & self._in_cca


MACS: dict[str, type[Mac]] = {
    "none": NoMac,
    "jitter": Jitter,
    "csma": Dcf,
    "csma_802154": Csma802154,
}
"""MAC variants by name."""

MAC_KINDS: tuple[str, ...] = tuple(MACS)
"""Names accepted by `MacConfig.kind`."""

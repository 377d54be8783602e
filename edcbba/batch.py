"""A batch into a results store: which runs are left, then run them chunk by chunk.

Shared by ``edcbba run`` and :func:`edcbba.run_scenario`, so both write a folder the
same way. What only a command line does (progress, signals, messages) stays with the
caller: it sees each stored chunk through ``on_chunk`` and may wrap each write in
``write_guard`` (``edcbba run`` holds signals there, so a chunk is never half-written).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractContextManager
from dataclasses import dataclass

from edcbba.experiment import Executor, chunked
from edcbba.run import RunResult, RunSpec
from edcbba.store import ResultsStore
from edcbba.store_check import Verified


class WorkersStopped(RuntimeError):
    """The executor's workers died or its connection broke; the cause is chained."""


class StoreWriteFailed(RuntimeError):
    """A finished chunk could not be stored (a full disk, say).

    Attributes:
        error: the OS error the write raised (also chained as the cause).
    """

    def __init__(self, error: OSError) -> None:
        super().__init__(str(error))
        self.error = error


@dataclass(frozen=True)
class Pending:
    """A store opened for a batch: what its check found, and the runs still to do.

    Attributes:
        checked: the chunks that checked and those quarantined (with the reasons).
        stored: how many of the batch's runs are already stored without error.
        todo: the batch's runs not stored yet (or stored as failed), in batch order.
    """

    checked: Verified
    stored: int
    todo: list[RunSpec]


def open_batch(store: ResultsStore, specs: Sequence[RunSpec], force: bool = False) -> Pending:
    """Open the folder, check its parts (quarantining the damaged) and list what is left.

    Raises:
        StoreConflict: the folder holds another scenario's runs (and not ``force``).
        OSError: the folder cannot be written.
    """
    store.open(force=force)
    checked = store.verify()
    done = store.completed_ids()
    todo = [spec for spec in specs if spec.run_id not in done]
    return Pending(checked, len(specs) - len(todo), todo)


def run_batch(
    specs: Sequence[RunSpec],
    store: ResultsStore,
    executor: Executor,
    on_chunk: Callable[[list[RunResult]], None] | None = None,
    write_guard: Callable[[], AbstractContextManager[object]] = contextlib.nullcontext,
) -> int:
    """Run ``specs`` on ``executor`` in chunks, storing each chunk as it completes.

    The caller owns the executor and closes it (after this returns or raises), so it can
    first decide how to treat signals that arrive during the clean-up.

    Args:
        specs: the runs to do (see :func:`open_batch`).
        store: an opened store.
        executor: where the runs go.
        on_chunk: called with each chunk's results once they are stored.
        write_guard: a context manager factory each chunk's write runs inside.

    Returns:
        How many of the runs failed (each is stored with its error).

    Raises:
        WorkersStopped: the workers stopped (a dead pool, a lost connection).
        StoreWriteFailed: a chunk could not be written; the chunks before it are kept.
    """
    failed = 0
    batches = executor.run(chunked(specs, executor.workers), trace=store.trace)
    while True:
        try:
            results = next(batches, None)
        except (BrokenProcessPool, OSError) as exc:
            raise WorkersStopped(f"{type(exc).__name__}: {exc}") from exc
        if results is None:
            return failed
        try:
            with write_guard():
                store.write_chunk(results)
        except OSError as exc:
            raise StoreWriteFailed(exc) from exc
        failed += sum(1 for r in results if r.run.get("error"))
        if on_chunk is not None:
            on_chunk(results)

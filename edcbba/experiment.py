"""From a scenario to a batch of runs, and running them on one of three back ends.

The batch is the Cartesian product of the sweep with the replicates, in a fixed order;
every run is independent and seeded from (scenario seed, replicate), so its numbers do
not depend on where it ran, how many workers there were or in which order runs finished.

Back ends, behind one interface (:class:`Executor`): in this process (for debugging and
tests), local worker processes (one per core by default), and a Dask distributed cluster
(a scheduler address, or ``local`` to start a ``LocalCluster``). Runs travel in chunks,
so scheduling costs little next to the runs themselves.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Protocol

from edcbba.outcome import Outcome
from edcbba.run import RunResult, RunSpec, failed_result, run_one, simulate
from edcbba.scenario import Scenario


def expand(scenario: Scenario) -> list[RunSpec]:
    """Every run of the scenario: sweep points in order, replicates innermost."""
    specs = []
    for swept, resolved in scenario.run_settings():
        for replicate in range(scenario.replicates):
            specs.append(RunSpec(resolved, replicate, tuple(swept.items()), index=len(specs)))
    return specs


def same_world_runs(scenario: Scenario, point: int, replicate: int) -> dict[str, Outcome]:
    """Every swept protocol simulated on one world: one sweep point, one replicate.

    The world (agents, tasks, channel draws) depends on the replicate only, so each
    protocol meets the same instance. Where the scenario does not sweep the protocol,
    the one protocol it names is run.

    Args:
        scenario: the scenario as loaded (with its sweep).
        point: index of the sweep point in :meth:`Scenario.run_settings` order.
        replicate: replicate index.

    Returns:
        Protocol name -> its simulation's `Outcome`, in the order the sweep lists the
        protocols.

    Raises:
        IndexError: if ``point`` or ``replicate`` is out of range.
        ScenarioError: a swept key that does not exist or a value it cannot take.
    """
    points = scenario.run_settings()
    if not 0 <= point < len(points):
        raise IndexError(f"sweep point {point}: allowed 0..{len(points) - 1}")
    if not 0 <= replicate < scenario.replicates:
        raise IndexError(f"replicate {replicate}: allowed 0..{scenario.replicates - 1}")
    _, resolved = points[point]
    protocols = scenario.sweep.get("algorithm.protocol", [resolved.algorithm.protocol])
    outcomes = {}
    for protocol in protocols:
        variant = resolved.model_copy(
            update={"algorithm": resolved.algorithm.model_copy(update={"protocol": protocol})}
        )
        outcomes[protocol] = simulate(RunSpec(variant, replicate))
    return outcomes


def run_chunk(specs: Sequence[RunSpec]) -> list[RunResult]:
    """Run each spec; a run that raises is returned as a failed result, not raised."""
    results = []
    for spec in specs:
        try:
            results.append(run_one(spec))
        except Exception as exc:  # noqa: BLE001 - recorded with the run, the batch goes on
            error = f"{type(exc).__name__}: {exc}"
            results.append(failed_result(spec, error, traceback.format_exc()))
    return results


def chunked(specs: Sequence[RunSpec], workers: int, max_chunk: int = 16) -> list[list[RunSpec]]:
    """Chunks small enough to balance the load and to lose little if a worker dies."""
    size = max(1, min(max_chunk, len(specs) // max(1, workers * 8)))
    return [list(specs[i : i + size]) for i in range(0, len(specs), size)]


class Executor(Protocol):
    """Runs chunks of specs somewhere and yields each chunk's results as it completes."""

    workers: int

    def run(self, chunks: Sequence[list[RunSpec]]) -> Iterator[list[RunResult]]:
        """Yield the results of every chunk, in completion order."""
        ...

    def close(self) -> None:
        """Release workers and connections."""
        ...


class InProcessExecutor:
    """Runs every chunk here, one after the other."""

    workers = 1

    def run(self, chunks: Sequence[list[RunSpec]]) -> Iterator[list[RunResult]]:  # noqa: D102
        for chunk in chunks:
            yield run_chunk(chunk)

    def close(self) -> None:  # noqa: D102
        pass


class ProcessExecutor:
    """Local worker processes.

    A worker that dies takes only its chunk in flight with it: the pool is restarted
    once and the unfinished chunks go on.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def run(self, chunks: Sequence[list[RunSpec]]) -> Iterator[list[RunResult]]:  # noqa: D102
        remaining = list(chunks)
        restarts = 0
        while remaining:
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
            futures = {self._pool.submit(run_chunk, chunk): n for n, chunk in enumerate(remaining)}
            done_ids: set[int] = set()
            try:
                pending = set(futures)
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in finished:
                        results = future.result()
                        done_ids.add(futures[future])
                        yield results
                remaining = []
            except BrokenProcessPool:
                restarts += 1
                if restarts > 1:
                    raise
                remaining = [c for n, c in enumerate(remaining) if n not in done_ids]
            finally:
                self._pool.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:  # noqa: D102
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor:
    """A Dask distributed cluster: ``scheduler`` is ``tcp://HOST:PORT`` or ``local``."""

    def __init__(self, scheduler: str, workers: int) -> None:
        from dask.distributed import Client, LocalCluster

        self._cluster = None
        if scheduler == "local":
            self._cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            self._client = Client(self._cluster)
        else:
            self._client = Client(scheduler, timeout="20s")
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})) or workers)

    def run(self, chunks: Sequence[list[RunSpec]]) -> Iterator[list[RunResult]]:  # noqa: D102
        from dask.distributed import as_completed

        futures = [self._client.submit(run_chunk, chunk, pure=False) for chunk in chunks]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:  # noqa: D102
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(workers: int, scheduler: str | None = None) -> Executor:
    """The back end for ``--workers`` and ``--scheduler``."""
    if scheduler:
        return DaskExecutor(scheduler, workers)
    if workers <= 1:
        return InProcessExecutor()
    return ProcessExecutor(workers)


def default_workers() -> int:
    """One worker per core."""
    return os.cpu_count() or 1

"""From a scenario to a batch of runs, and running them in one or many processes.

The batch is the Cartesian product of the sweep with the replicates, in a fixed order;
every run is independent and seeded from (scenario seed, replicate), so results do not
depend on how many workers run them or in which order they finish.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from edcbba.run import RunResult, RunSpec, run_one
from edcbba.scenario import Scenario


def expand(scenario: Scenario) -> list[RunSpec]:
    """Every run of the scenario: sweep points in order, replicates innermost."""
    specs = []
    for swept, resolved in scenario.run_settings():
        for replicate in range(scenario.replicates):
            specs.append(
                RunSpec(resolved, replicate, tuple(swept.items()), index=len(specs))
            )
    return specs


def _run_chunk(specs: list[RunSpec]) -> list[tuple[int, RunResult]]:
    return [(spec.index, run_one(spec)) for spec in specs]


def _chunks(items: list[RunSpec], size: int) -> Iterator[list[RunSpec]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]


def default_workers() -> int:
    """One worker per core."""
    return os.cpu_count() or 1


def run_batch(
    specs: Iterable[RunSpec],
    workers: int = 1,
    on_result: Callable[[RunSpec, RunResult], None] | None = None,
) -> list[RunResult]:
    """Run every spec and return the results in spec order.

    Args:
        specs: the runs.
        workers: 1 runs in this process; more use that many local processes.
        on_result: called in this process as each run finishes (for progress).
    """
    specs = list(specs)
    by_index = {spec.index: spec for spec in specs}
    results: dict[int, RunResult] = {}
    if workers <= 1 or len(specs) <= 1:
        for spec in specs:
            results[spec.index] = run_one(spec)
            if on_result:
                on_result(spec, results[spec.index])
    else:
        # Small chunks keep every worker busy to the end; several per worker keep the
        # scheduling overhead small.
        size = max(1, min(16, len(specs) // (workers * 4)))
        with ProcessPoolExecutor(max_workers=workers) as pool:
            pending = {pool.submit(_run_chunk, chunk) for chunk in _chunks(specs, size)}
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    for index, result in future.result():
                        results[index] = result
                        if on_result:
                            on_result(by_index[index], result)
    return [results[spec.index] for spec in specs]

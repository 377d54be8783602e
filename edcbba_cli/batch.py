"""``edcbba run``: a scenario's batch into a results folder, with progress and a summary.

Exit codes: 0 every run stored, 1 some runs failed (each stored with its error), 2 bad
input or environment (one line on stderr, nothing created), 130 interrupted (Ctrl-C,
SIGTERM or SIGHUP: workers stopped, what was stored kept; the same command resumes).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from edcbba.batch import StoreWriteFailed, WorkersStopped, open_batch, run_batch
from edcbba.experiment import Executor, default_workers, expand, make_executor
from edcbba.scenario import ScenarioError, load_scenario
from edcbba.store import ResultsStore, StoreConflict
from edcbba_cli.interrupts import Interrupts
from edcbba_cli.output import console, errors, fail
from edcbba_cli.preflight import check_ns3_backend, check_out_folder, check_scheduler, describe
from edcbba_cli.summary import summary_table

if TYPE_CHECKING:
    from edcbba.run import RunResult, RunSpec


def run(
    scenario: Path = typer.Argument(..., help="scenario YAML file"),
    out: Path | None = typer.Option(None, "--out", help="results folder [default: results/NAME]"),
    workers: int = typer.Option(
        0, "--workers", help="worker processes; 1 runs in-process [default: one per core]"
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="Dask scheduler address tcp://HOST:PORT, or 'local' to start a LocalCluster",
    ),
    force: bool = typer.Option(
        False, "--force", help="if --out holds another scenario's runs, move them aside"
    ),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    trace: bool = typer.Option(
        False, "--trace", help="also write frames.parquet: every frame at every receiver"
    ),
) -> None:
    """Run every replicate of every sweep point into a results folder; resumes if stopped.

    Exit codes: 0 all runs stored, 1 some runs failed, 2 bad input or environment,
    130 interrupted.
    """
    with Interrupts() as signals:
        try:
            code = _batch(scenario, out, workers, scheduler, force, quiet, signals, trace)
        except KeyboardInterrupt:
            signals.stop_now()
            code = _interrupted()
    raise typer.Exit(code=code)


def _interrupted() -> int:
    errors.print("interrupted: run the same command again to resume", soft_wrap=True)
    return 130


def _batch(
    scenario: Path,
    out: Path | None,
    workers: int,
    scheduler: str | None,
    force: bool,
    quiet: bool,
    signals: Interrupts,
    trace: bool = False,
) -> int:
    """The batch, checks first; returns the exit code (bad input exits 2 from inside)."""
    try:
        sc, text = load_scenario(scenario)
        specs = expand(sc)
    except ScenarioError as exc:
        fail(str(exc))
    if workers < 0:
        fail(f"--workers = {workers}: must be 0 (one per core) or a positive count")
    check_ns3_backend(specs)
    n_workers = workers or default_workers()
    out_dir = out if out is not None else Path("results") / sc.name
    check_out_folder(out_dir)
    store = ResultsStore(out_dir, sc, text, trace=trace)
    try:
        store.check()
    except StoreConflict as exc:
        if not force:
            fail(str(exc))
    check_scheduler(scheduler)
    executor = _executor(n_workers, scheduler)
    try:
        todo = _open(store, specs, force, out_dir)
    except BaseException:
        executor.close()
        raise
    started = time.perf_counter()
    stopped, problem = _execute(executor, store, todo, sc.name, quiet, started, signals)
    if stopped == "storage":
        fail(problem)
    backend = f"Dask scheduler {scheduler}" if scheduler else f"{executor.workers} worker(s)"
    try:
        n_failed = _finish(store, specs, backend, out_dir, started)
    except OSError as exc:
        fail(f"cannot write the tables of {out_dir}: {describe(exc)}; the parts are kept")
    if stopped == "interrupted":
        return _interrupted()
    if problem:
        fail(problem)
    return 1 if n_failed else 0


def _open(store: ResultsStore, specs: list[RunSpec], force: bool, out_dir: Path) -> list[RunSpec]:
    """Open the folder, check its parts (quarantining the damaged); the runs still to do."""
    try:
        pending = open_batch(store, specs, force)
    except StoreConflict as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"--out = {str(out_dir)!r}: cannot write there: {describe(exc)}")
    checked = pending.checked
    if checked.quarantined:
        errors.print(
            f"quarantined {len(checked.quarantined)} damaged or unfinished part file(s) to "
            f"{out_dir / 'quarantine'}/ ({'; '.join(checked.reasons)}): "
            f"{', '.join(checked.quarantined)}; their runs are run again",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
    if pending.stored:
        console.print(f"resuming: {pending.stored} of {len(specs)} runs already stored")
    return pending.todo


def _executor(n_workers: int, scheduler: str | None) -> Executor:
    try:
        return make_executor(n_workers, scheduler)
    except ImportError as exc:
        fail(f"--scheduler needs Dask ({exc.name} missing): pip install 'dask[distributed]'")
    except Exception as exc:  # noqa: BLE001 - whatever answered there is not a scheduler
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if not isinstance(exc, OSError):
            reason = f"what answers is not one: {type(exc).__name__}"
        fail(f"--scheduler = {scheduler!r}: cannot connect to a Dask scheduler there ({reason})")


def _progress(quiet: bool) -> Progress:
    """The progress bar: runs done, failed, rate, time spent and left."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("failed {task.fields[failed]}"),
        TextColumn("{task.fields[rate]} runs/s"),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        console=console,
        disable=quiet or not console.is_terminal,
    )


def _execute(
    executor: Executor,
    store: ResultsStore,
    todo: list[RunSpec],
    name: str,
    quiet: bool,
    started: float,
    signals: Interrupts,
) -> tuple[str, str]:
    """Run ``todo`` on ``executor``, storing each chunk as it completes.

    Returns:
        How it stopped (``done``, ``interrupted``, ``workers`` or ``storage``) and, for the
        last two, the one-line error; the executor is closed in every case.
    """
    progress = _progress(quiet)
    failed = 0

    def advance(results: list[RunResult]) -> None:
        nonlocal failed
        failed += sum(1 for r in results if r.run.get("error"))
        done = progress.tasks[bar].completed + len(results)
        rate = done / max(time.perf_counter() - started, 1e-9)
        progress.update(bar, advance=len(results), failed=failed, rate=f"{rate:.1f}")

    try:
        with progress:
            bar = progress.add_task(name, total=len(todo), failed=0, rate="-")
            try:
                run_batch(todo, store, executor, on_chunk=advance, write_guard=signals.deferred)
            except WorkersStopped as exc:
                return "workers", f"the workers stopped ({exc}); " + (
                    "the runs stored so far are kept: run the same command again to resume"
                )
            except StoreWriteFailed as exc:
                return "storage", (
                    f"cannot store results in {store.dir}: {describe(exc.error)}; the runs stored "
                    "before are kept: fix this and run the same command again to resume"
                )
            return "done", ""
    except KeyboardInterrupt:
        signals.stop_now()
        return "interrupted", ""
    finally:
        if signals.received is not None:
            signals.stop_now()  # a signal held during the last write: stopping anyway
        executor.close()


def _finish(
    store: ResultsStore, specs: list[RunSpec], backend: str, out_dir: Path, started: float
) -> int:
    """Consolidate the stored parts; print the summary, the run count and the first error.

    Returns:
        The number of stored runs that failed.
    """
    frames = store.consolidate(specs)
    runs = frames["runs"]
    ok = runs[runs["error"].isna()] if "error" in runs else runs
    if len(ok):
        console.print(summary_table(ok, [key for key, _ in specs[0].swept]))
    n_failed = len(runs) - len(ok)
    console.print(
        f"{len(runs)} of {len(specs)} runs stored ({n_failed} failed) with {backend} "
        f"in {time.perf_counter() - started:.1f} s -> {out_dir}/"
    )
    if n_failed:
        first = runs.loc[runs["error"].notna(), "error"].iloc[0]
        console.print(f"failed runs are in runs.parquet with their error; first: {first}")
    return n_failed

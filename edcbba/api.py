"""The Python API: run a scenario into tables (or a folder) without the command line.

``run_scenario`` writes through the same store and batch loop as ``edcbba run``
(:mod:`edcbba.batch`), so a folder it writes is one ``edcbba run`` could resume, and the
tables it returns are the consolidated parquet files, read back.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path
from typing import Any

import yaml

from edcbba.batch import open_batch, run_batch
from edcbba.experiment import default_workers, expand, make_executor
from edcbba.results import Results, load_results
from edcbba.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from edcbba.store import ResultsStore

#: File name endings that make a one-line string a path rather than YAML text.
_YAML_SUFFIXES = (".yaml", ".yml")


def _read(scenario: str | Path | dict[str, Any]) -> tuple[Scenario, str]:
    """The validated scenario and its YAML text, from a path, YAML text or a mapping.

    A ``str`` is a path if it is one line and names an existing file or ends in
    ``.yaml``/``.yml``; otherwise it is YAML text. A mapping is written as YAML and read
    back, so it meets every check (sizes, budgets, duplicate keys) a file does.
    """
    if isinstance(scenario, Path):
        return load_scenario(scenario)
    if isinstance(scenario, dict):
        try:
            text = yaml.safe_dump(scenario, sort_keys=False)
        except yaml.YAMLError as exc:
            reason = " ".join(" ".join(str(arg) for arg in exc.args).split())[:200]
            raise ScenarioError(f"scenario mapping: cannot be written as YAML ({reason})") from None
        return parse_scenario(text, "scenario mapping"), text
    if isinstance(scenario, str):
        one_line = "\n" not in scenario.strip()
        if one_line and (scenario.strip().endswith(_YAML_SUFFIXES) or Path(scenario).is_file()):
            return load_scenario(scenario)
        return parse_scenario(scenario, "scenario text"), scenario
    raise ScenarioError(
        f"scenario: got {type(scenario).__name__}; give a path, YAML text or a dict"
    )


def run_scenario(
    scenario: str | Path | dict[str, Any],
    *,
    out: str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
) -> Results:
    """Run every replicate of every sweep point of a scenario; return the four tables.

    Args:
        scenario: a scenario file (str or Path), YAML text, or a dict of the same keys.
        out: a results folder, written exactly as ``edcbba run --out`` writes it (runs
            already stored there are skipped, so a stopped call resumes). None runs into a
            temporary folder, removed before returning.
        workers: worker processes; 1 runs in this process, 0 one per core.
        scheduler: a Dask scheduler address ``tcp://HOST:PORT``, or ``local``.

    Returns:
        The consolidated tables; ``folder`` is ``out`` or None. Failed runs are rows of
        ``runs`` with their ``error``, as in a folder; nothing is raised for them.

    Raises:
        ScenarioError: the scenario is unreadable or invalid (the message names the key,
            the value and what is allowed).
        ValueError: a negative ``workers``.
        StoreConflict: ``out`` holds another scenario's runs.
        WorkersStopped, StoreWriteFailed: as :func:`edcbba.batch.run_batch`.
        OSError: ``out`` cannot be written.
    """
    sc, text = _read(scenario)
    if workers < 0:
        raise ValueError(f"workers = {workers}: must be 0 (one per core) or a positive count")
    specs = expand(sc)
    if out is not None:
        return _run_into(Path(out), sc, text, specs, workers, scheduler)
    with tempfile.TemporaryDirectory(prefix="edcbba-") as tmp:
        results = _run_into(Path(tmp) / sc.name, sc, text, specs, workers, scheduler)
    return Results(results.runs, results.assignments, results.worlds, results.rounds, None)


def _run_into(
    folder: Path, sc: Scenario, text: str, specs: list, workers: int, scheduler: str | None
) -> Results:
    """The batch into ``folder`` (resumed if it holds some of it), then its tables."""
    store = ResultsStore(folder, sc, text)
    pending = open_batch(store, specs)
    if pending.checked.quarantined:
        warnings.warn(
            f"{folder}: quarantined {len(pending.checked.quarantined)} damaged part file(s) "
            f"({'; '.join(pending.checked.reasons)}); their runs are run again",
            stacklevel=3,
        )
    executor = make_executor(workers or default_workers(), scheduler)
    try:
        run_batch(pending.todo, store, executor)
    finally:
        executor.close()
    store.consolidate(specs)
    return load_results(folder)

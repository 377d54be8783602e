"""A results folder's tables in memory: :class:`Results` and :func:`load_results`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from edcbba.schema import OPTIONAL_TABLES, TABLES


@dataclass(frozen=True, eq=False)
class Results:
    """The tables of a batch, as the consolidated parquet files hold them.

    Attributes:
        runs: one row per run (failed runs included, with their ``error``).
        assignments: one row per task in an agent's final path.
        worlds: one row per agent and task position.
        rounds: one row per round of each run.
        folder: the results folder, or None when the runs went to a temporary one.
        frames: one row per frame and receiver, for a batch run with ``--trace``;
            None otherwise.
        tasks: mission mode: one row per task (arrival, agreement, service); None
            otherwise.
        events: mission mode: one row per event; None otherwise.
    """

    runs: pd.DataFrame
    assignments: pd.DataFrame
    worlds: pd.DataFrame
    rounds: pd.DataFrame
    folder: Path | None = None
    frames: pd.DataFrame | None = None
    tasks: pd.DataFrame | None = None
    events: pd.DataFrame | None = None

    def compare(
        self,
        by: str | Sequence[str],
        baseline: str | None = None,
        metrics: str | Sequence[str] | None = None,
    ) -> pd.DataFrame:
        """Per cell of ``by``: means, 95% t intervals, changes against ``baseline``.

        See :func:`edcbba.compare.compare`, which this calls on ``runs``.
        """
        from edcbba.compare import compare

        return compare(self.runs, by, baseline=baseline, metrics=metrics)


def load_results(folder: str | Path) -> Results:
    """Read the consolidated tables of a results folder written by ``edcbba run``.

    Raises:
        FileNotFoundError: the folder does not exist.
        ValueError: it is not a results folder (a table missing or unreadable); one line
            naming the folder.
    """
    path = Path(folder)
    if not path.is_dir():
        what = "is not a folder" if path.exists() else "does not exist"
        raise FileNotFoundError(f"{path}: {what}; give a results folder written by 'edcbba run'")
    frames = {}
    for name in TABLES:
        table = path / f"{name}.parquet"
        if name in OPTIONAL_TABLES and not table.is_file():
            continue
        if not table.is_file():
            raise ValueError(
                f"{path}: not a results folder (no {table.name}); give a folder written by "
                "'edcbba run'"
            )
        try:
            frames[name] = pd.read_parquet(table)
        except Exception as exc:  # noqa: BLE001 - any reader error: a damaged table
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ValueError(f"{path}: {table.name} cannot be read ({reason})") from None
    return Results(**frames, folder=path)

"""Reading a results folder, and the derived quantities every report uses.

Only the files of a results folder are read: ``runs.parquet``, ``rounds.parquet``,
``assignments.parquet`` and ``manifest.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

#: What identifies "the same world" across protocols: everything but the protocol.
WORLD_KEYS = ["n_agents", "n_tasks", "bundle_size", "replicate"]


@dataclass
class Results:
    """The tables of one results folder."""

    folder: Path
    runs: pd.DataFrame
    rounds: pd.DataFrame
    assignments: pd.DataFrame
    manifest: dict

    @classmethod
    def load(cls, folder: str | Path) -> Results:
        """Read a results folder written by ``edcbba run``.

        Raises:
            FileNotFoundError: if the folder has no ``runs.parquet``.
        """
        folder = Path(folder)
        runs_path = folder / "runs.parquet"
        if not runs_path.exists():
            raise FileNotFoundError(f"{folder}: no runs.parquet (is this a results folder?)")
        runs = pd.read_parquet(runs_path)
        if "error" in runs:
            runs = runs[runs["error"].isna()]
        rounds = pd.read_parquet(folder / "rounds.parquet")
        assignments = pd.read_parquet(folder / "assignments.parquet")
        manifest_path = folder / "manifest.json"
        manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
        return cls(folder, runs.reset_index(drop=True), rounds, assignments, manifest)

    def extra_keys(self) -> list[str]:
        """Swept keys other than the protocol, agent count, task count and bundle size."""
        skip = {"algorithm.protocol", "world.agents.count", "world.tasks.count",
                "algorithm.bundle_size"}  # fmt: skip
        return [c for c in self.runs.columns if "." in c and c not in skip]


def allocation_signature(assignments: pd.DataFrame) -> pd.Series:
    """One hashable value per run: every agent's path, in order, with its bids."""
    ordered = assignments.sort_values(["run_id", "agent", "order"])
    keyed = ordered.assign(
        item=list(zip(ordered["agent"], ordered["task"], ordered["bid"].round(9), strict=True))
    )
    return keyed.groupby("run_id")["item"].agg(tuple)


def paired(results: Results, a: str = "cbba", b: str = "ed-cbba") -> pd.DataFrame:
    """One row per world with the columns of protocol ``a`` and ``b`` side by side.

    Columns get the suffixes ``_a`` and ``_b``; ``same_allocation`` says whether the two
    final allocations are identical (every agent's path and bids).
    """
    keys = WORLD_KEYS + results.extra_keys()
    runs = results.runs
    left = runs[runs["protocol"] == a]
    right = runs[runs["protocol"] == b]
    merged = left.merge(right, on=keys, suffixes=("_a", "_b"), validate="one_to_one")
    signature = allocation_signature(results.assignments)
    merged["same_allocation"] = [
        signature.get(x, ()) == signature.get(y, ())
        for x, y in zip(merged["run_id_a"], merged["run_id_b"], strict=True)
    ]
    return merged


def broadcasts_under_window(rounds: pd.DataFrame, window: int) -> pd.Series:
    """Broadcasts of each run had it ended after ``window`` rounds without change.

    Replays the quiet termination rule on the per-round log: the run ends at the start
    of the first round that completes ``window`` consecutive rounds in which no agent's
    bids or winners changed; broadcasts are counted up to then. Valid for windows no
    longer than the one the run used (the log must reach that far).

    Returns:
        Series indexed by run_id; NaN where the log ends before the window is met.
    """
    frame = rounds.sort_values(["run_id", "round"])
    quiet = frame["changed_agents"].eq(0)
    # Length of the current streak of quiet rounds, per run.
    streak_id = (~quiet).groupby(frame["run_id"]).cumsum()
    streak = quiet.groupby([frame["run_id"], streak_id]).cumsum()
    ends = frame[streak >= window].groupby("run_id")["round"].min()
    cum = frame.groupby("run_id")["broadcasts"].cumsum() - frame["broadcasts"]
    sent_before = pd.Series(cum.values, index=pd.MultiIndex.from_frame(frame[["run_id", "round"]]))
    out = pd.Series(np.nan, index=frame["run_id"].unique(), dtype=float)
    for run_id, end in ends.items():
        out[run_id] = sent_before[(run_id, end)]
    return out


def reduction_percent(cbba: pd.Series, ed: pd.Series) -> float:
    """100 * (1 - mean(ED) / mean(CBBA)): the paper's percentage reduction.

    NaN when either series has no value (e.g. broadcasts to agreement in a cell where
    no run agreed).
    """
    # The store writes nullable columns, whose mean over no values is pd.NA, not NaN.
    reduction = 100.0 * (1.0 - ed.mean() / cbba.mean())
    return float("nan") if pd.isna(reduction) else float(reduction)


def open_report(folder: str | Path, out: str | Path | None) -> tuple[Results, Path, Path]:
    """Load a results folder and make the report's figures folder (under ``out`` if given)."""
    results = Results.load(folder)
    out_dir = Path(out) if out is not None else results.folder
    figures = out_dir / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    return results, out_dir, figures


#: The measures of :func:`summary_frame`: output column -> (runs column, aggregation).
#: Means of a to-agreement count (NA for a run that never agreed) are over the runs
#: that agreed: ``converged`` of ``runs``.
SUMMARY_MEASURES = {
    "converged": ("converged", "sum"),
    "rounds": ("rounds", "mean"),
    "frames": ("frames", "mean"),
    "frames_total": ("frames_total", "mean"),
    "frame_bytes_total": ("frame_bytes_total", "mean"),
    "total_score": ("total_score", "mean"),
}


def summary_frame(runs: pd.DataFrame, swept: list[str]) -> pd.DataFrame:
    """Per protocol and swept value: run count, runs converged and mean measures.

    Groups appear in the order of their first run; a missing swept value is a group
    of its own.

    Args:
        runs: one row per run (the ``runs`` table, failed runs left out).
        swept: the swept dotted keys; ``algorithm.protocol`` is covered by ``protocol``.

    Returns:
        One row per group: the group keys (``protocol``, then the other swept keys), then
        ``runs``, ``converged`` (how many converged), and the means of ``rounds``,
        ``frames`` (to agreement, over the runs that agreed; NaN if none did),
        ``frames_total`` and ``frame_bytes_total`` (to termination) and ``total_score``.
    """
    keys = summary_keys(swept)
    groups, rows = [], []
    for group, frame in runs.groupby(keys, sort=False, dropna=False):
        groups.append(group if isinstance(group, tuple) else (group,))
        row = {"runs": len(frame)}
        for column, (source, how) in SUMMARY_MEASURES.items():
            value = frame[source].sum() if how == "sum" else frame[source].mean()
            row[column] = int(value) if how == "sum" else _float(value)
        rows.append(row)
    # Key columns keep the runs table's dtypes: a swept count stays an integer.
    out = pd.DataFrame(
        {
            key: pd.Series([values[n] for values in groups], dtype=runs[key].dtype)
            for n, key in enumerate(keys)
        }
    )
    measures = pd.DataFrame(rows, columns=["runs", *SUMMARY_MEASURES])
    return pd.concat([out, measures], axis=1)


def _float(value: object) -> float:
    """A mean as a float; NaN for the NA of an empty mean."""
    return float("nan") if pd.isna(value) else float(value)


def summary_keys(swept: list[str]) -> list[str]:
    """The group keys of :func:`summary_frame`: the protocol, then the other swept keys."""
    return ["protocol"] + [k for k in swept if k != "algorithm.protocol"]


def markdown_table(frame: pd.DataFrame, floatfmt: str = ".1f") -> str:
    """A table as GitHub markdown; floats formatted with ``floatfmt``."""
    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    lines = [header, rule]
    for row in frame.to_dict("records"):
        cells = [format(v, floatfmt) if isinstance(v, float) else str(v) for v in row.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)

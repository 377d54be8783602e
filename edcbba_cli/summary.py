"""The summary table ``edcbba run`` prints at the end of a batch."""

from __future__ import annotations

import math

import pandas as pd
from rich.table import Table

from analysis.results import summary_frame, summary_keys

#: Header of each measure column of :func:`analysis.results.summary_frame`.
HEADERS = {
    "runs": "runs",
    "converged": "agreed",
    "rounds": "rounds",
    "frames": "frames to\nagreement",
    "frames_total": "frames\ntotal",
    "frame_bytes_total": "kB on air\ntotal",
    "total_score": "total\nscore",
}

#: Scale of a measure's printed mean (bytes as kB).
SCALE = {"frame_bytes_total": 1e-3}


#: The mean columns, in order.
MEANS = [column for column in HEADERS if column not in ("runs", "converged")]


def _mean(value: float, scale: float) -> str:
    return "-" if math.isnan(value) else f"{value * scale:.1f}"


#: A mission's summary: header -> (runs column, scale), means over runs.
MISSION_HEADERS = {
    "tasks\ndone": ("tasks_completed", 1.0),
    "tasks\narrived": ("tasks_total", 1.0),
    "served\ntwice": ("tasks_served_twice", 1.0),
    "reward\nrealised": ("reward_realised", 1.0),
    "latency\nmean s": ("assignment_latency_mean_s", 1.0),
    "frames\ntotal": ("frames_total", 1.0),
    "kB on air\ntotal": ("frame_bytes_total", 1e-3),
}


def mission_summary_table(runs: pd.DataFrame, swept: list[str]) -> Table:
    """Per protocol and swept value of a mission batch: tasks, reward, latency, frames."""
    keys = summary_keys(swept)
    table = Table(title="summary: means over runs, to the mission's end")
    for key in keys:
        table.add_column(".".join(key.split(".")[-2:]).replace(".", "\n"), no_wrap=True)
    table.add_column("runs", justify="right", no_wrap=True)
    for header in MISSION_HEADERS:
        table.add_column(header, justify="right", no_wrap=True)
    for values, group in runs.groupby(keys, sort=False, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        means = [
            _mean(float(group[column].astype(float).mean()), scale)
            for column, scale in MISSION_HEADERS.values()
        ]
        table.add_row(*(str(v) for v in values), str(len(group)), *means)
    return table


def summary_table(runs: pd.DataFrame, swept: list[str]) -> Table:
    """Per protocol and swept value: runs agreed, mean frames and bytes, mean total score.

    Frames are every transmission on the air (digests and fragments included); frames
    to agreement are averaged over the runs that agreed (the ``agreed`` n/N). A mission
    batch gets `mission_summary_table`.
    """
    if "tasks_total" in runs and runs["tasks_total"].notna().any():
        return mission_summary_table(runs, swept)
    keys = summary_keys(swept)
    frame = summary_frame(runs, swept)
    table = Table(title="summary: means over runs; frames to agreement over the agreed (n/N)")
    for key in keys:
        table.add_column(".".join(key.split(".")[-2:]).replace(".", "\n"), no_wrap=True)
    for header in HEADERS.values():
        table.add_column(header, justify="right", no_wrap=True)
    columns = [frame[key] for key in keys] + [frame[column] for column in HEADERS]
    for row in zip(*columns, strict=True):
        values, (n, converged, *means) = row[: len(keys)], row[len(keys) :]
        table.add_row(
            *(str(v) for v in values),
            str(n),
            f"{converged}/{n}",
            *(
                _mean(mean, SCALE.get(column, 1.0))
                for column, mean in zip(MEANS, means, strict=True)
            ),
        )
    return table

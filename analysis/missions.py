"""The report of a mission study: re-planning cost and outcome against a swept setting.

Per cell (swept value and protocol): means over the replicates with 95% t intervals of
what a mission costs and what it achieves. ``frames_per_event`` is the one derived
measure: ``frames_total / (tasks_total + agents_failed)``, every task (each needs an
allocation, the starting ones included) and every crash counting as one event. The
other measures are the runs table's (README glossary). Paired changes against CBBA on
the same world (replicate) come from `edcbba.compare`.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.results import markdown_table, open_report
from analysis.study import _facets, _with_interval, mean_ci
from analysis.study_figures import key_label, plot_study
from edcbba.compare import compare

#: The figure's six panels: (column, axis label, kind).
MISSION_METRICS = [
    ("frames_total", "frames over the mission", "mean"),
    ("frames_per_event", "frames per event (task or crash)", "mean"),
    ("assignment_latency_mean_s", "assignment latency, mean over tasks (s)", "mean"),
    ("reward_realised", "reward realised", "mean"),
    ("tasks_unfinished", "tasks unfinished at the end", "mean"),
    ("tasks_served_twice", "tasks served twice", "mean"),
]

#: The report table's means, in order.
TABLE_MEASURES = (
    "tasks_total",
    "tasks_completed",
    "tasks_served_twice",
    "reward_realised",
    "assignment_latency_mean_s",
    "assignment_latency_max_s",
    "frames_total",
    "frames_per_event",
    "frame_bytes_total",
    "liveness_beacons",
    "failures_presumed",
    "false_presumptions",
)

#: Paired against CBBA's run on the same world.
VERSUS_MEASURES = ("frames_total", "frame_bytes_total", "reward_realised",
                   "assignment_latency_mean_s", "tasks_unfinished")  # fmt: skip


def is_mission(runs: pd.DataFrame) -> bool:
    """Whether the runs are missions (their mission measures are set)."""
    return "tasks_total" in runs and bool(runs["tasks_total"].notna().any())


def with_frames_per_event(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs with ``frames_per_event`` (the module docstring's definition)."""
    events = runs["tasks_total"].astype(float) + runs["agents_failed"].astype(float)
    return runs.assign(frames_per_event=runs["frames_total"].astype(float) / events)


def summary(runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """One row per cell of ``keys`` (the protocol last): means and interval half-widths."""
    rows = []
    for key, group in runs.groupby(keys, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(keys, key, strict=True))
        row["runs"] = len(group)
        for metric in dict.fromkeys([m for m, _, _ in MISSION_METRICS] + list(TABLE_MEASURES)):
            row[metric], row[f"{metric}_ci"] = mean_ci(group[metric])
        rows.append(row)
    return pd.DataFrame(rows)


def versus_cbba(runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Each protocol against CBBA on the same worlds: paired % change, 95% t interval."""
    if "cbba" not in set(runs["protocol"]):
        return pd.DataFrame()
    changes = compare(runs, [*keys, "protocol"], baseline="cbba", metrics=VERSUS_MEASURES)
    changes = changes[changes["protocol"] != "cbba"]
    rows = []
    for key, group in changes.groupby([*keys, "protocol"], sort=False):
        row = dict(zip([*keys, "protocol"], key, strict=True))
        for metric in VERSUS_MEASURES:
            change = group[group["metric"] == metric].iloc[0]
            row[f"{metric}_pct"] = float(change["vs_baseline_pct"])
            row[f"{metric}_pct_low"] = float(change["vs_baseline_ci_low"])
            row[f"{metric}_pct_high"] = float(change["vs_baseline_ci_high"])
        rows.append(row)
    return _with_interval(pd.DataFrame(rows), VERSUS_MEASURES)


def write_mission_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """Figures and REPORT.md for a mission study; returns the report's path."""
    results, out_dir, figures = open_report(folder, out)
    runs, swept = _facets(results.runs)
    runs = with_frames_per_event(runs[runs["error"].isna()])
    x = swept[0] if swept else None
    facet = swept[1] if len(swept) > 1 else None
    keys = [k for k in (facet, x) if k] + ["protocol"]
    table = summary(runs, keys)
    name = results.manifest.get("scenario", results.folder.name)
    drawn = []
    for value, part in table.groupby(facet, sort=False) if facet else [(None, table)]:
        stem = f"mission_{facet}={value}" if facet else "mission"
        path = figures / f"{stem.replace('/', '_').replace(', ', '+')}.png"
        subtitle = f", {key_label(facet)} = {value}" if facet else ""
        plot_study(part, x, f"{name}{subtitle}", path, metrics=MISSION_METRICS)
        drawn.append(path.name)
    shown = table[[*keys, "runs", *TABLE_MEASURES]]
    lines = [
        f"# Mission study: `{name}`",
        "",
        f"{len(runs)} runs; "
        + (f"x axis `{x}`" if x else "one bar per protocol")
        + (f", one figure per `{facet}`" if facet else "")
        + ". Means over the replicates of each cell, every count up to the mission's "
        "end, as the README's glossary defines them (a frame is every transmission on "
        "the air, liveness beacons included); `frames_per_event` = frames_total / "
        "(tasks_total + agents_failed).",
        "",
        markdown_table(shown, ".3g"),
        "",
        *[f"![{p}](figures/{p})" for p in drawn],
        "",
    ]
    # Paired on the runs table's own columns (a derived column would read as a parameter).
    against = versus_cbba(runs.drop(columns="frames_per_event"), [k for k in (facet, x) if k])
    if not against.empty:
        lines += [
            "## Against CBBA on the same worlds",
            "",
            "Per cell, the change against CBBA's run on the same world (replicate), in "
            "percent: per world 100 (x - x_CBBA) / x_CBBA, its mean over the worlds and "
            "[95% t interval] (negative: less). `edcbba compare DIR --by KEY --baseline "
            "cbba` gives the same numbers.",
            "",
            markdown_table(against, ".4g"),
            "",
        ]
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return report

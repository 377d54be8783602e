"""A protocol comparison over a swept network setting (loss, MAC, team size), with CIs.

The x axis is the first swept key other than the protocol; a second one, if any, gives
one figure per value. Each protocol is a line; every point is a mean over replicates
with a 95% confidence interval (Student t for means, Wilson for rates). A sweep over the
protocol alone gets one bar per protocol. The figures are :mod:`analysis.study_figures`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.results import allocation_signature, markdown_table, open_report
from analysis.study_figures import METRICS, key_label, plot_study
from edcbba.compare import compare, mean_interval
from edcbba.schema import AGREEMENT_MEASURES

#: The report table's means, in order, beside the figures' (README glossary names).
TABLE_MEASURES = (
    "convergence_time_s",
    "frames",
    "frames_total",
    "frame_bytes_total",
    "broadcasts_total",
    "digests_total",
    "score_ratio",
)

#: The measures compared with the baseline run of the same world, per world.
VERSUS_MEASURES = (
    "frames_total",
    "frame_bytes_total",
    "frames",
    "broadcasts_total",
    "convergence_time_s",
)


def mean_ci(values: pd.Series) -> tuple[float, float]:
    """Mean and half-width of its 95% t interval (`edcbba.compare.mean_interval`).

    The half-width is 0 for a single value (nothing to draw), NaN for none.
    """
    n, mean, low, high = mean_interval(values.astype("Float64").to_numpy(float, na_value=np.nan))
    return mean, (0.0 if n == 1 else (high - low) / 2)


def wilson(successes: int, n: int) -> tuple[float, float, float]:
    """A rate and its 95% Wilson interval (low, high)."""
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    z = 1.959963984540054
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, centre - half, centre + half


def _swept(runs: pd.DataFrame) -> list[str]:
    return [
        c for c in runs.columns
        if "." in c and c != "algorithm.protocol" and runs[c].nunique(dropna=False) > 1
    ]  # fmt: skip


def _facets(runs: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """The swept keys as (x, facet): beyond two, the others join into one facet column.

    A facet value is then every other key's value, in sweep order ("10, 20" for
    ``world.agents.count, world.tasks.count``), so no two cells share a figure line.
    """
    swept = _swept(runs)
    if len(swept) <= 2:
        return runs, swept
    rest = swept[1:]
    name = ", ".join(rest)
    joined = runs[rest].astype(str).agg(", ".join, axis=1)
    return runs.assign(**{name: joined}), [swept[0], name]


def _with_score_ratio(runs: pd.DataFrame, x: str | None) -> pd.DataFrame:
    """Total score relative to the lossless run of the same world and protocol, if any."""
    runs = runs.copy()
    runs["score_ratio"] = np.nan
    if x is None or "loss" not in x:
        return runs
    base = runs[runs[x].astype(float) == 0.0]
    if base.empty:
        return runs
    keys = ["protocol", "replicate", "n_agents", "n_tasks", "bundle_size"]
    ref = base.set_index(keys)["total_score"]
    idx = pd.MultiIndex.from_frame(runs[keys])
    runs["score_ratio"] = runs["total_score"].to_numpy(dtype=float) / ref.reindex(idx).to_numpy(
        dtype=float
    )
    return runs


def summary(runs: pd.DataFrame, x: str | None, facet: str | None) -> pd.DataFrame:
    """One row per (facet, x, protocol): rates and means with their intervals."""
    keys = [k for k in (facet, x) if k] + ["protocol"]
    rows = []
    for key, group in runs.groupby(keys, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(keys, key, strict=True))
        ok = group["converged"].astype(bool)
        rate, low, high = wilson(int(ok.sum()), len(group))
        row.update(runs=len(group), converged=100 * rate, conv_low=100 * low, conv_high=100 * high)
        row["agreed"] = int(ok.sum())
        # A to-agreement measure is NA in the runs that never agreed: its mean is theirs.
        for metric in dict.fromkeys([m for m, _, _ in METRICS[1:]] + list(TABLE_MEASURES)):
            row[metric], row[f"{metric}_ci"] = mean_ci(group[metric])
        stalled = group[~ok]
        row["conflicts_when_stalled"] = float(stalled["conflicts"].mean()) if len(stalled) else 0.0
        rows.append(row)
    return pd.DataFrame(rows)


def versus_baseline(
    runs: pd.DataFrame,
    assignments: pd.DataFrame,
    keys: list[str],
    baseline: str = "cbba",
) -> pd.DataFrame:
    """Each protocol against ``baseline`` on the same worlds, per cell of ``keys``.

    A world is a replicate of a cell: every protocol ran on it. Columns: how many worlds,
    in how many the final allocation (every agent's path and bids) equals the baseline's,
    and for each of :data:`VERSUS_MEASURES` the paired change of `edcbba.compare`: the
    mean over worlds of ``100 (x - x_base) / x_base`` (``{metric}_pct``) and its 95% t
    interval (``{metric}_pct_low``, ``{metric}_pct_high``). A to-agreement measure pairs
    only the worlds where both runs agreed.
    """
    if baseline not in set(runs["protocol"]):
        return pd.DataFrame()
    changes = compare(runs, [*keys, "protocol"], baseline=baseline, metrics=VERSUS_MEASURES)
    changes = changes.set_index([*keys, "protocol", "metric"])
    signature = allocation_signature(assignments)
    runs = runs.assign(allocation=runs["run_id"].map(signature))
    world = [*keys, "replicate"]
    base = runs[runs["protocol"] == baseline].set_index(world)
    rows = []
    for key, group in runs.groupby([*keys, "protocol"], sort=False):
        *cell, protocol = key
        if protocol == baseline:
            continue
        where = pd.MultiIndex.from_frame(group[world]) if keys else pd.Index(group["replicate"])
        ref = base.reindex(where)
        ours = group.set_index(where)
        same = [a == b for a, b in zip(ours["allocation"], ref["allocation"], strict=True)]
        row = dict(zip(keys, cell, strict=True))
        row.update(protocol=protocol, worlds=len(group), same_allocation=int(np.sum(same)))
        for metric in VERSUS_MEASURES:
            change = changes.loc[(*cell, protocol, metric)]
            row[f"{metric}_pct"] = float(change["vs_baseline_pct"])
            row[f"{metric}_pct_low"] = float(change["vs_baseline_ci_low"])
            row[f"{metric}_pct_high"] = float(change["vs_baseline_ci_high"])
        rows.append(row)
    return pd.DataFrame(rows)


def _with_interval(table: pd.DataFrame, measures=VERSUS_MEASURES) -> pd.DataFrame:
    """The paired changes of ``measures`` as one readable cell each: ``mean [low, high]``."""
    shown = table.copy()
    for metric in measures:
        mean, low, high = (shown.pop(f"{metric}_pct{s}") for s in ("", "_low", "_high"))
        shown[f"{metric} %"] = [
            _change(m, lo, hi) for m, lo, hi in zip(mean, low, high, strict=True)
        ]
    return shown


def _change(mean: float, low: float, high: float) -> str:
    """``+1.2 [-0.3, +2.7]``; ``-`` where nothing paired, no interval from one world."""
    if np.isnan(mean):
        return "-"
    return f"{mean:+.1f}" + ("" if np.isnan(low) else f" [{low:+.1f}, {high:+.1f}]")


def _agreed(table: pd.DataFrame) -> list[str]:
    return [f"{a}/{n}" for a, n in zip(table["agreed"], table["runs"], strict=True)]


def write_study_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """Figures and REPORT.md for a protocol comparison; returns the report's path."""
    results, out_dir, figures = open_report(folder, out)
    runs, swept = _facets(results.runs)
    x = swept[0] if swept else None
    facet = swept[1] if len(swept) > 1 else None
    runs = _with_score_ratio(runs, x)
    table = summary(runs, x, facet)
    name = results.manifest.get("scenario", results.folder.name)
    drawn = []
    for value, by_f in table.groupby(facet, sort=False) if facet else [(None, table)]:
        stem = f"study_{facet}={value}" if facet else "study"
        path = figures / f"{stem.replace('/', '_').replace(', ', '+')}.png"
        subtitle = f", {key_label(facet)} = {value}" if facet else ""
        plot_study(by_f, x, f"{name}{subtitle}", path)
        drawn.append(path.name)
    keys = [k for k in (facet, x) if k] + ["protocol"]
    shown = table[[*keys, "runs"]].assign(agreed=_agreed(table))
    shown = pd.concat([shown, table[[*TABLE_MEASURES, "conflicts_when_stalled"]]], axis=1)
    lines = [
        f"# Protocol comparison: `{name}`",
        "",
        f"{len(runs)} runs; " + (f"x axis `{x}`" if x else "one bar per protocol")
        + (f", one figure per `{facet}`" if facet else "")
        + ". Counts as the README's glossary defines them: a frame is every transmission "
        "on the air (full messages, digests, fragments); frame bytes are on-air bytes, "
        "headers included. Means over the replicates of each cell; "
        + ", ".join(f"`{m}`" for m in TABLE_MEASURES if m in AGREEMENT_MEASURES)
        + " are counted up to agreement and averaged over the runs that agreed (`agreed`, "
        "n/N); `_total` counts run to termination, over every run.",
        "",
        markdown_table(shown, ".3g"),
        "",
        *[f"![{p}](figures/{p})" for p in drawn],
        "",
    ]
    against = versus_baseline(runs, results.assignments, [k for k in (facet, x) if k])
    if not against.empty:
        lines += [
            "## Against CBBA on the same worlds",
            "",
            "Per cell: worlds, how many end in CBBA's allocation (every agent's path and "
            "bids), and the change against CBBA's run on the same world, in percent: per "
            "world 100 (x - x_CBBA) / x_CBBA, its mean over the worlds and [95% t "
            "interval] (negative: fewer). To-agreement measures pair the worlds where "
            "both runs agreed. `edcbba compare DIR --by KEY --baseline cbba` gives the "
            "same numbers.",
            "",
            markdown_table(_with_interval(against), ".4g"),
            "",
        ]
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return report

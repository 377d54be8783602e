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
from scipy import stats

from analysis.results import (
    allocation_signature,
    markdown_table,
    open_report,
    reduction_percent,
)
from analysis.study_figures import METRICS, key_label, plot_study


def mean_ci(values: pd.Series) -> tuple[float, float]:
    """Mean and half-width of its 95% confidence interval (Student t)."""
    v = values.dropna().astype(float).to_numpy()
    if v.size == 0:
        return float("nan"), float("nan")
    if v.size == 1:
        return float(v[0]), 0.0
    half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return float(v.mean()), float(half)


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
        for metric, _, _ in METRICS[1:]:
            source = group[ok] if metric in ("convergence_time_s", "broadcasts") else group
            row[metric], row[f"{metric}_ci"] = mean_ci(source[metric])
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
    the percentage fewer full broadcasts and bytes up to termination and fewer full
    broadcasts up to agreement (means over the cell's runs, agreement counts over the
    runs that agreed), and time to agreement as a multiple of the baseline's.
    """
    if baseline not in set(runs["protocol"]):
        return pd.DataFrame()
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
        ok, ref_ok = ours["converged"].astype(bool), ref["converged"].astype(bool)

        row = dict(zip(keys, cell, strict=True))
        row.update(
            protocol=protocol,
            worlds=len(group),
            same_allocation=int(np.sum(same)),
            full_fewer_total_pct=reduction_percent(
                ref["broadcasts_total"], ours["broadcasts_total"]
            ),
            bytes_fewer_total_pct=reduction_percent(
                ref["bytes_sent_total"], ours["bytes_sent_total"]
            ),
            full_fewer_to_agreement_pct=reduction_percent(
                ref["broadcasts"][ref_ok], ours["broadcasts"][ok]
            ),
            time_ratio=float(
                ours["convergence_time_s"][ok].astype(float).mean()
                / ref["convergence_time_s"][ref_ok].astype(float).mean()
            ),
        )
        rows.append(row)
    return pd.DataFrame(rows)


def write_study_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """Figures and REPORT.md for a protocol comparison; returns the report's path."""
    results, out_dir, figures = open_report(folder, out)
    runs = results.runs
    swept = _swept(runs)
    x = swept[0] if swept else None
    facet = swept[1] if len(swept) > 1 else None
    runs = _with_score_ratio(runs, x)
    table = summary(runs, x, facet)
    name = results.manifest.get("scenario", results.folder.name)
    drawn = []
    for value, by_f in table.groupby(facet, sort=False) if facet else [(None, table)]:
        stem = f"study_{facet}={value}" if facet else "study"
        path = figures / f"{stem.replace('/', '_')}.png"
        subtitle = f", {key_label(facet)} = {value}" if facet else ""
        plot_study(by_f, x, f"{name}{subtitle}", path)
        drawn.append(path.name)
    shown = table[
        [
            c for c in table.columns
            if not c.endswith("_ci") and c not in ("conv_low", "conv_high", "agreed")
        ]  # fmt: skip
    ]
    lines = [
        f"# Protocol comparison: `{name}`",
        "",
        f"{len(runs)} runs; " + (f"x axis `{x}`" if x else "one bar per protocol")
        + (f", one figure per `{facet}`" if facet else "")
        + ". Means over the replicates of each cell; rounds and broadcasts to agreement over "
        "the runs that agreed. Full broadcasts carry (y, z, s); digests are counted apart "
        "and included in bytes.",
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
            "bids), percentage fewer full broadcasts and bytes than CBBA up to termination "
            "and fewer full broadcasts up to agreement, and time to agreement as a multiple "
            "of CBBA's.",
            "",
            markdown_table(against, ".4g"),
            "",
        ]
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return report

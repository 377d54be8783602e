"""A protocol comparison over a swept network setting (loss, MAC, team size), with CIs.

The x axis is the first swept key other than the protocol; a second one, if any, gives
one figure per value. Each protocol is a line; every point is a mean over replicates
with a 95% confidence interval (Student t for means, Wilson for rates).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from analysis.results import (  # noqa: E402
    allocation_signature,
    markdown_table,
    open_report,
    reduction_percent,
)

METRICS = [
    ("converged", "runs converged (%)", "rate"),
    ("convergence_time_s", "time to agreement (s)", "mean"),
    ("broadcasts", "full broadcasts to agreement", "mean"),
    ("broadcasts_total", "full broadcasts to termination", "mean"),
    ("bytes_sent_total", "bytes sent to termination", "mean"),
    ("score_ratio", "total score / lossless run's", "mean"),
]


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


def _plot(table: pd.DataFrame, x: str, title: str, path: Path) -> None:
    fig, axes = plt.subplots(2, 3, figsize=(15, 8), constrained_layout=True)
    for ax, (metric, label, kind) in zip(axes.flat, METRICS, strict=True):
        if kind == "mean" and table[metric].isna().all():
            ax.text(0.5, 0.5, f"{label}:\nnot measured in this sweep", ha="center",
                    va="center", transform=ax.transAxes)  # fmt: skip
            ax.set_axis_off()
            continue
        for protocol, by_p in table.groupby("protocol", sort=False):
            xs = by_p[x].astype(float) if by_p[x].dtype != object else by_p[x]
            if kind == "rate":
                # Clipped: at a rate of 0 or 1 rounding can put the bound a hair inside.
                lo = (by_p["converged"] - by_p["conv_low"]).clip(lower=0)
                hi = (by_p["conv_high"] - by_p["converged"]).clip(lower=0)
                ax.errorbar(xs, by_p["converged"], yerr=[lo, hi], marker="o", capsize=3,
                            label=protocol)  # fmt: skip
            else:
                ax.errorbar(xs, by_p[metric], yerr=by_p[f"{metric}_ci"], marker="o", capsize=3,
                            label=protocol)  # fmt: skip
        ax.set_xlabel(x)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title + " (means with 95% confidence intervals)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
    if x is not None:
        for value, by_f in table.groupby(facet, sort=False) if facet else [(None, table)]:
            stem = f"study_{facet}={value}" if facet else "study"
            path = figures / f"{stem.replace('/', '_')}.png"
            _plot(by_f, x, f"{name}" + (f", {facet} = {value}" if facet else ""), path)
            drawn.append(path.name)
    shown = table[
        [c for c in table.columns if not c.endswith("_ci") and c not in ("conv_low", "conv_high")]
    ]
    lines = [
        f"# Protocol comparison: `{name}`",
        "",
        f"{len(runs)} runs; x axis `{x}`" + (f", one figure per `{facet}`" if facet else "")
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

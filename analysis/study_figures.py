"""The protocol-comparison figures: lines over a swept key, or bars per protocol.

Every panel draws one measure of :data:`METRICS` from the summary table of
:func:`analysis.study.summary` with its 95% interval. Protocols keep one colour in
sweep order (tab10). Lines at the same x are offset a little along x so that their
error bars stay visible; panels that average only the runs that agreed say how many
did, point by point.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from edcbba.schema import AGREEMENT_MEASURES  # noqa: E402

#: (column, axis label, kind): kind "rate" has Wilson bounds, "mean" a t half-width.
METRICS = [
    ("converged", "runs agreed (%)", "rate"),
    ("convergence_time_s", "time to agreement (s)", "mean"),
    ("frames", "frames to agreement", "mean"),
    ("frames_total", "frames to termination", "mean"),
    ("frame_bytes_total", "bytes on the air to termination", "mean"),
    ("score_ratio", "total score / lossless run's", "mean"),
]

#: Measures averaged over the runs that agreed only (the others over every run).
AGREED_ONLY = frozenset(AGREEMENT_MEASURES)

#: Readable axis names of the swept keys; any other key is named by its last part.
KEY_LABELS = {
    "channel.loss.p": "loss probability p",
    "channel.loss.p_good_to_bad": "good-to-bad probability p_GB",
    "channel.loss.p_bad_to_good": "bad-to-good probability p_BG",
    "channel.loss.mean_loss": "mean loss",
    "channel.loss.ber": "bit error rate",
    "channel.phy.error_model": "error model",
    "world.agents.mobility.speed_max_mps": "top speed (m/s)",
    "channel.range_m": "range (m)",
    "channel.mac.kind": "MAC",
    "events.0.rate_per_s": "task arrivals per second",
    "events.1.rate_per_s": "crashes per second",
    "world.agents.speed_mps": "agent speed (m/s)",
    "world.agents.count": "agents N_a",
    "world.tasks.count": "tasks N_t",
    "algorithm.bundle_size": "bundle size K",
    "algorithm.round_s": "round length (s)",
    "algorithm.protocol": "protocol",
}

#: Lines are offset by this fraction of the smallest x spacing, spread over protocols.
OFFSET_FRACTION = 0.25


def key_label(key: str) -> str:
    """A readable name for a dotted scenario key (its last part if not in the map).

    Several keys joined by ", " (a facet of every swept key but the first) get each
    their own name.
    """
    if ", " in key:
        return ", ".join(key_label(part) for part in key.split(", "))
    return KEY_LABELS.get(key, key.rsplit(".", 1)[-1].replace("_", " "))


def _bounds(rows: pd.DataFrame, metric: str, kind: str) -> tuple[pd.Series, list]:
    """The values of a measure and their error bars (lower, upper)."""
    if kind == "rate":
        # Clipped: at a rate of 0 or 1 rounding can put the bound a hair inside.
        lo = (rows["converged"] - rows["conv_low"]).clip(lower=0)
        hi = (rows["conv_high"] - rows["converged"]).clip(lower=0)
        return rows["converged"], [lo, hi]
    half = rows[f"{metric}_ci"]
    return rows[metric], [half, half]


def _positions(table: pd.DataFrame, x: str) -> tuple[dict, float, bool]:
    """Where each x value is drawn, the smallest spacing, and whether x gets its own ticks.

    Positive values spanning two decades or more are drawn at their logarithm (a bit
    error rate from 1e-6 to 1e-3), each labelled with its value.
    """
    values = list(dict.fromkeys(table[x]))
    try:
        numeric = [float(v) for v in values]
        categorical = False
        if min(numeric) > 0 and max(numeric) >= 100 * min(numeric):
            numeric = [math.log10(v) for v in numeric]
            categorical = True
    except (TypeError, ValueError):
        numeric = [float(i) for i in range(len(values))]
        categorical = True
    where = dict(zip(values, numeric, strict=True))
    gaps = np.diff(np.unique(numeric))
    return where, float(gaps.min()) if gaps.size else 1.0, categorical


def _agreed_note(ax, xs, ys, rows: pd.DataFrame, color) -> None:
    """Write n/N agreed under each point of a measure averaged over agreed runs."""
    for xv, yv, n, agreed in zip(xs, ys, rows["runs"], rows["agreed"], strict=True):
        if np.isfinite(yv):
            ax.annotate(f"{agreed}/{n}", (xv, yv), textcoords="offset points", xytext=(0, -10),
                        ha="center", fontsize=6, color=color)  # fmt: skip


def _line_panel(ax, table: pd.DataFrame, x: str, metric: str, kind: str, colors: dict) -> None:
    """One measure against x, a line per protocol, each shifted slightly along x."""
    where, spacing, categorical = _positions(table, x)
    protocols = list(colors)
    step = OFFSET_FRACTION * spacing / max(len(protocols), 1)
    for i, protocol in enumerate(protocols):
        rows = table[table["protocol"] == protocol]
        if rows.empty:
            continue
        shift = (i - (len(protocols) - 1) / 2) * step
        xs = np.array([where[v] for v in rows[x]]) + shift
        ys, yerr = _bounds(rows, metric, kind)
        ax.errorbar(xs, ys, yerr=yerr, marker="o", ms=4, capsize=3, color=colors[protocol],
                    label=protocol)  # fmt: skip
        if metric in AGREED_ONLY:
            _agreed_note(ax, xs, ys.to_numpy(dtype=float), rows, colors[protocol])
    if categorical:
        ax.set_xticks(list(where.values()), [f"{v:g}" if isinstance(v, float) else str(v)
                                             for v in where])  # fmt: skip
    ax.set_xlabel(key_label(x))


def _bar_panel(ax, table: pd.DataFrame, metric: str, kind: str, colors: dict) -> None:
    """One measure, a bar per protocol with its interval."""
    rows = table.set_index("protocol").reindex(list(colors)).reset_index()
    ys, yerr = _bounds(rows, metric, kind)
    xs = np.arange(len(rows))
    ax.bar(xs, ys, yerr=yerr, capsize=4, color=[colors[p] for p in rows["protocol"]],
           label=list(rows["protocol"]))  # fmt: skip
    ax.set_xticks(xs, list(rows["protocol"]), rotation=20, ha="right", fontsize=8)
    if metric in AGREED_ONLY:
        for xv, n, agreed in zip(xs, rows["runs"], rows["agreed"], strict=True):
            ax.annotate(f"{agreed}/{n} agreed", (xv, 0), textcoords="offset points",
                        xytext=(0, 3), ha="center", fontsize=7)  # fmt: skip


def protocol_colors(protocols) -> dict:
    """One tab10 colour per protocol, in the order given (the sweep's)."""
    cmap = plt.get_cmap("tab10")
    return {p: cmap(i % 10) for i, p in enumerate(dict.fromkeys(protocols))}


def plot_study(
    table: pd.DataFrame, x: str | None, title: str, path: Path, metrics=None
) -> None:
    """Six panels, one per measure: lines against ``x``, or bars if ``x`` is None.

    Args:
        table: the summary rows of one figure (one per x and protocol).
        x: the swept key on the x axis, or None for one bar per protocol.
        title: the figure's title.
        path: the PNG file to write.
        metrics: six ``(column, label, kind)`` panels [default: :data:`METRICS`].
    """
    colors = protocol_colors(table["protocol"])
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.4), constrained_layout=True)
    for ax, (metric, label, kind) in zip(axes.flat, metrics or METRICS, strict=True):
        if kind == "mean" and table[metric].isna().all():
            ax.text(0.5, 0.5, f"{label}:\nnot measured in this sweep", ha="center",
                    va="center", transform=ax.transAxes)  # fmt: skip
            ax.set_axis_off()
            continue
        if x is None:
            _bar_panel(ax, table, metric, kind, colors)
        else:
            _line_panel(ax, table, x, metric, kind, colors)
        ax.set_ylabel(label)
        if metric in AGREED_ONLY:
            ax.set_title("over the runs that agreed (n/N agreed)", fontsize=9)
        ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color=c, marker="o", lw=2) for c in colors.values()]
    fig.legend(handles, list(colors), loc="outside lower center", ncol=min(len(colors), 6),
               fontsize=9, frameon=False)  # fmt: skip
    fig.suptitle(title + " (means with 95% confidence intervals)")
    fig.savefig(path, dpi=110)
    plt.close(fig)

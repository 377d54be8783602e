"""The cross-check of the two channel backends: the same agents over netsim and ns-3.

Runs the ``channel-ns3-*`` scenarios (resuming what is stored under ``--results``) and
writes ``docs/ns3-crosscheck/REPORT.md`` and its figure: per scenario, backend and
protocol, the runs that agreed (Wilson interval) and means with 95% t intervals of
rounds, frames, delivery ratio (receptions over every receiver of every frame:
``receptions / (transmissions (N_a - 1))``: messages delivered over every receiver of
every message that went on the air; over 802.11 a message is one frame, over 802.15.4 it
may be several), drops by reason and wall time per run; then, per
world (the same replicate on both backends), the paired difference ns-3 minus netsim
with its 95% t interval.

    python -m studies.ns3_crosscheck [--results results] [--out docs/ns3-crosscheck]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.results import markdown_table  # noqa: E402
from analysis.study import wilson  # noqa: E402
from edcbba.api import run_scenario  # noqa: E402
from edcbba.compare import mean_interval  # noqa: E402

SCENARIOS = ("channel-ns3-wifi", "channel-ns3-async", "channel-ns3-sync",
             "channel-ns3-sync-default", "channel-ns3-wpan", "channel-ns3-wpan-async")  # fmt: skip
ROOT = Path(__file__).parents[1]
#: Means per cell, in the table's order.
MEASURES = ("rounds", "convergence_time_s", "frames_total", "delivery_ratio",
            "drops_collision", "drops_half_duplex", "drops_sinr", "drops_mac_give_up",
            "wall_time_s")  # fmt: skip
#: Paired ns-3 - netsim differences per world.
PAIRED = ("rounds", "frames_total", "delivery_ratio", "drops_collision", "drops_half_duplex",
          "drops_sinr", "drops_mac_give_up")  # fmt: skip


def load(results: Path) -> pd.DataFrame:
    """Every scenario's runs, run (or resumed) now, with the derived delivery ratio."""
    frames = []
    for name in SCENARIOS:
        runs = run_scenario(ROOT / "scenarios" / f"{name}.yaml", out=results / name, workers=2).runs
        runs = runs[runs["error"].isna()].copy()
        runs["scenario"] = name
        if "channel.backend" not in runs:
            runs["channel.backend"] = "netsim (default DCF)"
        others = runs["n_agents"].astype(float) - 1.0
        runs["delivery_ratio"] = runs["receptions"].astype(float) / (
            runs["transmissions"].astype(float) * others
        )
        frames.append(runs)
    return pd.concat(frames, ignore_index=True)


def _ci(values: pd.Series) -> str:
    n, mean, low, high = mean_interval(values.astype(float).to_numpy())
    if n == 0 or np.isnan(mean):
        return "-"
    digits = 3 if abs(mean) < 10 else 1
    if n < 2:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {(high - low) / 2:.{digits}f}"


def cells(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per scenario, backend and protocol."""
    rows = []
    keys = ["scenario", "channel.backend", "protocol"]
    for key, group in runs.groupby(keys, sort=False):
        ok = group["converged"].astype(bool)
        rate, low, high = wilson(int(ok.sum()), len(group))
        row = dict(zip(keys, key, strict=True))
        row["agreed"] = f"{int(ok.sum())}/{len(group)} [{100 * low:.0f}, {100 * high:.0f}]%"
        row.update({m: _ci(group[m]) for m in MEASURES})
        rows.append(row)
    return pd.DataFrame(rows)


def paired(runs: pd.DataFrame) -> pd.DataFrame:
    """ns-3 minus netsim per world (replicate), per scenario and protocol."""
    rows = []
    for (name, protocol), group in runs.groupby(["scenario", "protocol"], sort=False):
        by = group.set_index(["channel.backend", "replicate"])
        if "ns3" not in set(group["channel.backend"]) or "netsim" not in set(
            group["channel.backend"]
        ):
            continue
        row = {"scenario": name, "protocol": protocol}
        for metric in PAIRED:
            a = by.loc["ns3", metric].astype(float)
            b = by.loc["netsim", metric].astype(float).reindex(a.index)
            n, mean, low, high = mean_interval((a - b).to_numpy())
            row[f"{metric} (ns-3 - netsim)"] = f"{mean:+.3g} [{low:+.3g}, {high:+.3g}]"
        rows.append(row)
    return pd.DataFrame(rows)


def figure(runs: pd.DataFrame, path: Path) -> None:
    """Agreement, frames and delivery ratio per cell, with intervals."""
    order = list(dict.fromkeys(zip(runs["scenario"], runs["protocol"], strict=True)))
    backends = list(dict.fromkeys(runs["channel.backend"]))
    colors = dict(zip(backends, plt.get_cmap("tab10").colors, strict=False))
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.5), constrained_layout=True)
    width = 0.8 / len(backends)
    panels = (
        ("converged", "runs agreed (%)"),
        ("frames_total", "frames to termination"),
        ("delivery_ratio", "delivery ratio"),
    )
    for ax, (metric, label) in zip(axes, panels, strict=True):
        for b, backend in enumerate(backends):
            xs, ys, errs = [], [], []
            for x, (name, protocol) in enumerate(order):
                group = runs[(runs["scenario"] == name) & (runs["protocol"] == protocol)
                             & (runs["channel.backend"] == backend)]  # fmt: skip
                if group.empty:
                    continue
                if metric == "converged":
                    ok = int(group["converged"].astype(bool).sum())
                    rate, low, high = wilson(ok, len(group))
                    y, err = 100 * rate, [[100 * (rate - low)], [100 * (high - rate)]]
                else:
                    n, y, low, high = mean_interval(group[metric].astype(float).to_numpy())
                    err = [[y - low], [high - y]]
                xs.append(x + (b - (len(backends) - 1) / 2) * width)
                ys.append(y)
                errs.append(err)
            if xs:
                yerr = np.array(errs).reshape(len(xs), 2).T
                ax.bar(xs, ys, width=width, yerr=yerr, capsize=3, color=colors[backend],
                       label=backend)  # fmt: skip
        ax.set_xticks(range(len(order)), [f"{n.removeprefix('channel-ns3-')}\n{p}"
                                          for n, p in order], fontsize=7)  # fmt: skip
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    fig.suptitle("the same agents over netsim and ns-3 3.37 (means, 95% intervals)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Run (or resume) the scenarios and write the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=ROOT / "results")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "ns3-crosscheck")
    args = parser.parse_args()
    runs = load(args.results)
    (args.out / "figures").mkdir(parents=True, exist_ok=True)
    figure(runs, args.out / "figures" / "crosscheck.png")
    lines = [
        "# The same agents over netsim and ns-3 3.37",
        "",
        f"{len(runs)} runs of the `channel-ns3-*` scenarios (`python -m studies.ns3_crosscheck`). "
        "Per cell: runs agreed with their 95% Wilson interval; means ± 95% t half-widths. "
        "`delivery_ratio` = receptions / (transmissions (N_a - 1)): messages delivered over "
        "every receiver of every message that went on the air (over 802.11 a message is "
        "one frame; over 802.15.4 it may be several); frames count every transmission "
        "on the air, fragments included (README glossary); `wall_time_s` is one run on "
        "one worker.",
        "",
        markdown_table(cells(runs)),
        "",
        "![crosscheck.png](figures/crosscheck.png)",
        "",
        "## ns-3 against netsim on the same worlds",
        "",
        "Per world (the same replicate, hence the same agents and tasks): ns-3's value "
        "minus netsim's, mean [95% t interval].",
        "",
        markdown_table(paired(runs)),
        "",
        "## Reading",
        "",
        "Written by hand from these tables: `docs/README.md`, section `ns3-crosscheck/`.",
        "",
    ]
    (args.out / "REPORT.md").write_text("\n".join(lines))
    print(f"wrote {args.out / 'REPORT.md'}")


if __name__ == "__main__":
    main()

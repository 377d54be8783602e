"""The ED-CBBA paper's evaluation, figure by figure, from a results folder.

``write_report(folder)`` draws the paper's figures (its Figs. 3-8) into
``folder/figures/`` and writes ``folder/REPORT.md`` with the comparison table. Every
reduction is given under both counts: broadcasts up to convergence (the oracle's first
agreed round) and up to termination (the quiet rule the runs used).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.results import (  # noqa: E402
    Results,
    broadcasts_under_window,
    markdown_table,
    open_report,
    paired,
    reduction_percent,
)

#: The paper's reported maximum reductions (its Figs. 4-7 and text), percent.
PAPER_MAX_REDUCTION = {1: 52, 2: 48, 3: 45, 4: 40, 5: 40, 6: 40, 7: 40, 8: 40}

COUNTS = {
    "termination": ("broadcasts_total", "to termination (quiet rule)"),
    "convergence": ("broadcasts", "to convergence"),
}
COLORS = {"cbba": "tab:red", "ed-cbba": "tab:blue"}


def reduction_table(pairs: pd.DataFrame) -> pd.DataFrame:
    """Per (K, N_a): mean broadcasts of each protocol and the reduction under both counts."""
    rows = []
    for (k, n_agents), group in pairs.groupby(["bundle_size", "n_agents"]):
        row = {"bundle_size": int(k), "n_agents": int(n_agents), "runs": len(group)}
        for count, (column, _) in COUNTS.items():
            # Up to convergence: the worlds where both agreed (the count is NA otherwise).
            both = group.dropna(subset=[f"{column}_a", f"{column}_b"])
            row[f"cbba_{count}"] = float(both[f"{column}_a"].mean())
            row[f"ed_{count}"] = float(both[f"{column}_b"].mean())
            row[f"reduction_{count}"] = reduction_percent(
                both[f"{column}_a"].astype(float), both[f"{column}_b"].astype(float)
            )
        rows.append(row)
    return pd.DataFrame(rows)


def window_table(results: Results, pairs: pd.DataFrame, windows: list[int]) -> pd.DataFrame:
    """Max and mean reduction per K had the runs ended after ``w`` quiet rounds."""
    rows = []
    for window in windows:
        counted = broadcasts_under_window(results.rounds, window)
        a = pairs["run_id_a"].map(counted)
        b = pairs["run_id_b"].map(counted)
        frame = pairs.assign(count_a=a, count_b=b).dropna(subset=["count_a", "count_b"])
        for k, by_k in frame.groupby("bundle_size"):
            per_n = [
                reduction_percent(g["count_a"], g["count_b"]) for _, g in by_k.groupby("n_agents")
            ]
            rows.append(
                {"window": window, "bundle_size": int(k), "max": max(per_n),
                 "mean": float(np.mean(per_n))}  # fmt: skip
            )
    return pd.DataFrame(rows)


# Figures ----------------------------------------------------------------------


def _boxes(ax, data: pd.DataFrame, column: str, color: str, title: str) -> None:
    groups = sorted(data["n_agents"].unique())
    values = [data.loc[data["n_agents"] == n, column].astype(float).to_numpy() for n in groups]
    ax.boxplot(values, positions=range(len(groups)), widths=0.6, showfliers=False,
               medianprops={"color": "black"}, boxprops={"color": color})  # fmt: skip
    ax.plot(range(len(groups)), [v.mean() for v in values], "D", color=color, ms=4,
            label="mean")  # fmt: skip
    ax.set_xticks(range(len(groups)), [str(g) for g in groups])
    ax.set_xlabel("number of agents $N_a$")
    ax.set_ylabel("broadcasts per run")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left")


def _protocol_means(ax, data: pd.DataFrame, column: str, ylabel: str, title: str) -> None:
    """One line per protocol: the mean of a paired column against N_a."""
    for suffix, protocol, style in (("_a", "cbba", "o-"), ("_b", "ed-cbba", "x--")):
        means = data.groupby("n_agents")[f"{column}{suffix}"].mean()
        ax.plot(means.index, means.values, style, color=COLORS[protocol], label=protocol.upper())
    ax.set_xlabel("number of agents $N_a$")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)


def figure_per_bundle(pairs: pd.DataFrame, table: pd.DataFrame, k: int, path: Path) -> None:
    """The paper's Figs. 4-6 for one K, under both counts."""
    data = pairs[pairs["bundle_size"] == k]
    fig, axes = plt.subplots(2, 4, figsize=(15, 7), constrained_layout=True)
    sub = table[table["bundle_size"] == k]
    for row, (count, (column, label)) in enumerate(COUNTS.items()):
        _boxes(axes[row, 0], data, f"{column}_a", COLORS["cbba"], f"(a) CBBA, {label}")
        _boxes(axes[row, 1], data, f"{column}_b", COLORS["ed-cbba"], f"(b) ED-CBBA, {label}")
        ax = axes[row, 2]
        ax.plot(sub["n_agents"], sub[f"reduction_{count}"], "o-", color="tab:green")
        ax.axhline(PAPER_MAX_REDUCTION[k], ls="--", color="grey",
                   label=f"paper: up to {PAPER_MAX_REDUCTION[k]}%")  # fmt: skip
        ax.set_xlabel("number of agents $N_a$")
        ax.set_ylabel("reduction in broadcasts (%)")
        ax.set_ylim(0, 100)
        ax.set_title(f"(c) ED-CBBA vs CBBA, {label}", fontsize=9)
        ax.legend(fontsize=7)
    _protocol_means(axes[0, 3], data, "total_distance_m", "total distance travelled (m)",
                    "(d) total distance (mean over runs)")  # fmt: skip
    _protocol_means(axes[1, 3], data, "convergence_round", "rounds to convergence",
                    "(e) iterations to convergence (mean over runs)")  # fmt: skip
    fig.suptitle(f"K = {k}: broadcasts of CBBA and ED-CBBA, ideal synchronous network")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_reduction_large_k(table: pd.DataFrame, path: Path) -> None:
    """The paper's Fig. 7: reduction against N_a for K = 4..8, under both counts."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True, sharey=True)
    for ax, (count, (_, label)) in zip(axes, COUNTS.items(), strict=True):
        for k in sorted(table["bundle_size"].unique()):
            if k < 4:
                continue
            sub = table[table["bundle_size"] == k]
            ax.plot(sub["n_agents"], sub[f"reduction_{count}"], "o-", label=f"K = {k}")
        ax.axhline(40, ls="--", color="grey", label="paper: up to 40%")
        ax.set_xlabel("number of agents $N_a$")
        ax.set_ylabel("reduction in broadcasts (%)")
        ax.set_ylim(0, 100)
        ax.set_title(f"ED-CBBA vs CBBA, {label}", fontsize=10)
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_computation_time(runs: pd.DataFrame, path: Path) -> None:
    """The paper's Fig. 8: computation time of a run against N_a and K."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True, sharey=True)
    for ax, protocol in zip(axes, ("cbba", "ed-cbba"), strict=True):
        sub = runs[runs["protocol"] == protocol]
        for k, by_k in sub.groupby("bundle_size"):
            means = by_k.groupby("n_agents")["wall_time_s"].mean()
            ax.plot(means.index, means.values, "o-", label=f"K = {k}")
        ax.set_xlabel("number of agents $N_a$")
        ax.set_ylabel("wall time of one run (s)")
        ax.set_title(f"{protocol.upper()}: simulation of one run, to termination", fontsize=10)
        ax.legend(fontsize=8, ncol=2)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_broadcasts_per_round(results: Results, pairs: pd.DataFrame, path: Path) -> dict:
    """The paper's Fig. 3: broadcasts in each iteration of one run, both protocols."""
    n_agents = int(pairs["n_agents"].median())
    n_agents = min(pairs["n_agents"].unique(), key=lambda n: abs(n - n_agents))
    k = int(sorted(pairs["bundle_size"].unique())[min(1, pairs["bundle_size"].nunique() - 1)])
    choice = pairs[(pairs["n_agents"] == n_agents) & (pairs["bundle_size"] == k)]
    choice = choice.sort_values("replicate").iloc[0]
    fig, ax = plt.subplots(figsize=(7, 3.8), constrained_layout=True)
    for suffix, protocol in (("_a", "cbba"), ("_b", "ed-cbba")):
        log = results.rounds[results.rounds["run_id"] == choice[f"run_id{suffix}"]]
        log = log[log["round"] < log["round"].max()]  # the run ended at the last one
        ax.step(log["round"], log["broadcasts"], where="post", color=COLORS[protocol],
                label=protocol.upper())  # fmt: skip
    ax.axvline(choice["convergence_round_a"], ls=":", color="black",
               label=f"agreement (round {choice['convergence_round_a']})")  # fmt: skip
    ax.set_xlabel("iteration (round)")
    ax.set_ylabel("broadcasts in the round")
    ax.set_title(f"one run: N_a = {n_agents}, K = {k}, replicate {choice['replicate']}")
    ax.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return {"n_agents": int(n_agents), "bundle_size": k, "replicate": int(choice["replicate"])}


# Report -----------------------------------------------------------------------


def write_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """Draw the figures and write REPORT.md for a results folder; returns the report path."""
    results, out_dir, figures = open_report(folder, out)
    pairs = paired(results)
    if pairs.empty:
        raise ValueError(f"{folder}: needs runs of both cbba and ed-cbba on the same worlds")
    table = reduction_table(pairs)
    bundle_sizes = sorted(table["bundle_size"].unique())
    shown = _draw_figures(results, pairs, table, bundle_sizes, figures)
    windows_frame = window_table(results, pairs, _windows(results, pairs))
    summary_frame = _summary(pairs, table, bundle_sizes)
    lines = [
        *_introduction(results, pairs, bundle_sizes),
        markdown_table(summary_frame),
        "",
        _agreement(pairs),
        "",
        _reading(pairs, summary_frame, windows_frame),
        "",
        *_tasks_section(pairs),
        *_windows_section(windows_frame),
        *_figures_section(shown, bundle_sizes),
        "## Per configuration",
        "",
        markdown_table(table),
        "",
    ]
    report = out_dir / "REPORT.md"
    report.write_text("\n".join(lines))
    return report


def _draw_figures(
    results: Results, pairs: pd.DataFrame, table: pd.DataFrame, bundle_sizes: list, figures: Path
) -> dict:
    """The paper's Figs. 3-8 into ``figures``; returns which run Fig. 3 shows."""
    shown = figure_broadcasts_per_round(results, pairs, figures / "fig3_broadcasts_per_round.png")
    for k in bundle_sizes:
        figure_per_bundle(pairs, table, k, figures / f"fig4-6_bundle_{k}.png")
    if any(k >= 4 for k in bundle_sizes):
        figure_reduction_large_k(table, figures / "fig7_reduction_k4-8.png")
    figure_computation_time(results.runs, figures / "fig8_computation_time.png")
    return shown


def _windows(results: Results, pairs: pd.DataFrame) -> list[int]:
    """The quiet windows to recount with: those no longer than the one the runs used."""
    quiet_rounds = results.manifest.get("resolved_scenario", {}).get("algorithm", {}).get(
        "quiet_rounds"
    )
    max_window = int(pairs["n_agents"].min()) if quiet_rounds is None else int(quiet_rounds)
    return sorted({w for w in (1, 2, 3, 4, 5, 6, 8, 10) if w <= max_window})


def _summary(pairs: pd.DataFrame, table: pd.DataFrame, bundle_sizes: list) -> pd.DataFrame:
    """Per K: the paper's maximum reduction beside ours, and how often the runs agree."""
    summary = []
    for k in bundle_sizes:
        sub = table[table["bundle_size"] == k]
        by_k = pairs[pairs["bundle_size"] == k]
        summary.append(
            {
                "K": int(k),
                "paper max %": PAPER_MAX_REDUCTION.get(int(k), float("nan")),
                "ours max % (termination)": sub["reduction_termination"].max(),
                "ours mean % (termination)": sub["reduction_termination"].mean(),
                "ours max % (convergence)": sub["reduction_convergence"].max(),
                "ours mean % (convergence)": sub["reduction_convergence"].mean(),
                "same allocation %": 100 * by_k["same_allocation"].mean(),
                "same iterations %": 100
                * (by_k["convergence_round_a"] == by_k["convergence_round_b"]).mean(),
                "T <= N_min D %": 100
                * (by_k["convergence_round_a"] <= by_k["round_bound_a"]).mean(),
            }
        )
    return pd.DataFrame(summary)


def _introduction(results: Results, pairs: pd.DataFrame, bundle_sizes: list) -> list[str]:
    """Title, what was run, and how the reductions are counted."""
    n_runs = len(results.runs)
    total_wall = float(results.runs["wall_time_s"].sum())
    scenario = results.manifest.get("scenario", "")
    return [
        f"# Reproduction of the ED-CBBA paper's evaluation: `{scenario}`",
        "",
        f"{n_runs} runs ({len(pairs)} worlds, each run with CBBA and with ED-CBBA), "
        f"N_a = {', '.join(str(n) for n in sorted(pairs['n_agents'].unique()))}, "
        f"K = {', '.join(str(k) for k in bundle_sizes)}, "
        f"N_t = {', '.join(str(n) for n in sorted(pairs['n_tasks'].unique()))}, "
        f"{int(pairs.groupby(['n_agents', 'bundle_size']).size().min())} worlds per "
        "configuration; ideal synchronous network; package version "
        f"{results.manifest.get('version', '?')}. Summed run time {total_wall:.0f} s.",
        "",
        "Reduction = 100 (1 - mean ED-CBBA broadcasts / mean CBBA broadcasts) per "
        "configuration (K, N_a); max and mean are over N_a. Two counts: up to "
        "**convergence** (the first round at which every agent holds the same bids and "
        "winners and each task's winner holds it; over the worlds where both protocols "
        "agreed), and up to **termination** (the run's quiet rule: no agent's bids or "
        "winners changed for N_a rounds, the MIT-ACL rule). "
        + _frames_note(results.runs),
        "",
    ]


def _frames_note(runs: pd.DataFrame) -> str:
    """Whether the paper's count (full broadcasts) is also the frame count here."""
    same_total = bool((runs["frames_total"] == runs["broadcasts_total"]).all())
    agreed = runs[runs["converged"].astype(bool)]
    same_upto = bool((agreed["frames"] == agreed["broadcasts"]).all())
    if same_total and same_upto:
        return (
            "On this ideal channel every broadcast is one frame (no digests, no "
            "fragments, nothing superseded): the broadcast counts are the frame counts "
            "(`frames`, `frames_total`) of every run."
        )
    return (
        "Broadcasts are full messages; the frame counts (`frames`, `frames_total`) "
        "differ from them in some runs."
    )


def _agreement(pairs: pd.DataFrame) -> str:
    """How often ED-CBBA ends where CBBA does, and how the round bound holds."""
    distance_diff = (pairs["total_distance_m_b"] - pairs["total_distance_m_a"]).abs()
    return (
        f"ED-CBBA's allocation equals CBBA's in {100 * pairs['same_allocation'].mean():.1f}% "
        f"of worlds; iteration counts to convergence are equal in "
        f"{100 * (pairs['convergence_round_a'] == pairs['convergence_round_b']).mean():.1f}%; "
        f"the largest total-distance difference is {distance_diff.max():.3g} m; "
        f"T <= N_min * D holds in "
        f"{100 * (pairs['convergence_round_a'] <= pairs['round_bound_a']).mean():.1f}% of "
        f"runs (largest T / (N_min D) = "
        f"{(pairs['convergence_round_a'] / pairs['round_bound_a']).max():.2f})."
    )


def _windows_section(windows: pd.DataFrame) -> list[str]:
    """The runs recounted under shorter quiet windows, and the one closest to the paper."""
    closest = _closest_window(windows)
    return [
        "## Which counting rule gives the paper's numbers",
        "",
        "The same runs, recounted as if each had ended after w rounds without any change "
        "(w = N_a is the termination rule above; convergence is w = 0 for ED-CBBA's silent "
        "tail):",
        "",
        markdown_table(
            windows.pivot(index="window", columns="bundle_size", values="max")
            .rename(columns=lambda k: f"K={k} max %")
            .reset_index()
        ),
        "",
        ""
        if closest is None
        else f"Closest to the paper's maxima: w = {closest[0]} quiet rounds (mean absolute "
        f"difference {closest[1]:.1f} percentage points over K).",
        "",
    ]


def _figures_section(shown: dict, bundle_sizes: list) -> list[str]:
    """The list of figures drawn."""
    return [
        "## Figures",
        "",
        f"- `figures/fig3_broadcasts_per_round.png`: one run (N_a = {shown['n_agents']}, "
        f"K = {shown['bundle_size']}), broadcasts in each round.",
        *[
            f"- `figures/fig4-6_bundle_{k}.png`: K = {k}: box plots of broadcasts (mean "
            "marked), reduction against N_a, total distance, iterations; both counts."
            for k in bundle_sizes
        ],
        "- `figures/fig7_reduction_k4-8.png`: reduction against N_a for K = 4..8."
        if any(k >= 4 for k in bundle_sizes)
        else "",
        "- `figures/fig8_computation_time.png`: wall time of one simulated run.",
        "",
    ]


def _closest_window(windows: pd.DataFrame) -> tuple[int, float] | None:
    """The quiet window whose max reductions come closest to the paper's maxima.

    Returns:
        ``(window, mean absolute difference over K in percentage points)``, or None when
        no window was recounted.
    """
    if windows.empty:
        return None
    errors = []
    for window, by_w in windows.groupby("window"):
        paper = by_w["bundle_size"].map(PAPER_MAX_REDUCTION)
        errors.append((float(np.mean(np.abs(by_w["max"] - paper))), int(window)))
    error, window = min(errors)
    return window, error


def _reading(pairs: pd.DataFrame, summary: pd.DataFrame, windows: pd.DataFrame) -> str:
    """A plain-language reading of the comparison, with its numbers computed."""
    stuck = pairs[~pairs["converged_a"].astype(bool) | ~pairs["converged_b"].astype(bool)]
    conv_mean = summary["ours mean % (convergence)"].mean()
    term_max = summary["ours max % (termination)"]
    paper = summary["paper max %"]
    lines = [
        "## Reading",
        "",
        f"- Counted to convergence, ED-CBBA saves {conv_mean:.1f}% of CBBA's broadcasts on "
        "average (before agreement almost every agent's bids or winners change in almost "
        "every round, so almost every agent broadcasts under Eq. 6 too).",
        f"- Counted to termination by the quiet rule (N_a silent rounds), it saves "
        f"{term_max.min():.0f}-{term_max.max():.0f}% at most, "
        f"{(term_max - paper).mean():+.0f} points from the paper's maxima: CBBA keeps "
        "broadcasting through the quiet window, ED-CBBA is silent in it.",
    ]
    closest = _closest_window(windows)
    if closest is not None:
        window, error = closest
        lines.append(
            f"- The paper's maxima come back when a run ends {window} rounds after the last "
            f"change (within {error:.1f} points on average over K): its numbers match a "
            "short fixed quiet window, not the count to agreement and not the N_a window."
        )
    both = int((~stuck["converged_a"].astype(bool) & ~stuck["converged_b"].astype(bool)).sum())
    lines.append(
        f"- {len(stuck)} of {len(pairs)} worlds did not reach agreement with one or both "
        f"protocols ({both} with both): the per-agent timestamps of CBBA's table "
        "tie in lock-step rounds, a stale winner entry then meets no rule that replaces "
        "it, and the run either stays quiet in disagreement or cycles to the round cap."
        if len(stuck)
        else "- Every world reached agreement with both protocols."
    )
    return "\n".join(lines)


def _tasks_section(pairs: pd.DataFrame) -> list[str]:
    """Where the number of tasks was swept: the reduction per N_t, both counts."""
    if pairs["n_tasks"].nunique() < 2:
        return []
    rows = []
    for (n_tasks, k), group in pairs.groupby(["n_tasks", "bundle_size"]):
        per_n = reduction_table(group)
        rows.append(
            {
                "N_t": int(n_tasks),
                "K": int(k),
                "max % (termination)": per_n["reduction_termination"].max(),
                "mean % (termination)": per_n["reduction_termination"].mean(),
                "max % (convergence)": per_n["reduction_convergence"].max(),
                "mean % (convergence)": per_n["reduction_convergence"].mean(),
                "mean rounds to agreement": float(group["convergence_round_a"].mean()),
            }
        )
    return [
        "## How much the number of tasks matters",
        "",
        "The paper does not state N_t; per N_t and K, over the swept team sizes:",
        "",
        markdown_table(pd.DataFrame(rows)),
        "",
    ]

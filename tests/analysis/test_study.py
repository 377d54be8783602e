"""The protocol-comparison report: the section against CBBA on the same worlds."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys

import pandas as pd
import pytest
from scipy import stats

from analysis.results import Results, allocation_signature, reduction_percent
from analysis.study import VERSUS_MEASURES, versus_baseline, write_study_report
from edcbba.compare import compare


@pytest.fixture(scope="module")
def loss_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    path = root / "s.yaml"
    path.write_text(
        """
name: study-smoke
seed: 7
replicates: 4
world: {agents: {count: 8, placement: chained}, tasks: {count: 16}}
algorithm: {protocol: cbba, bundle_size: 2, max_rounds: 400}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.0}}
sweep:
  channel.loss.p: [0.0, 0.3]
  algorithm.protocol: [cbba, ed-cbba-digest]
"""
    )
    out = root / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", "run", str(path), "--out", str(out), "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return Results.load(out)


def _paired(ours: pd.DataFrame, base: pd.DataFrame, metric: str) -> tuple[float, float, float]:
    """Mean and 95% t interval of the per-world % change, straight from the formula."""
    both = ours[metric].notna() & base[metric].notna()
    x = ours[metric][both].astype(float)
    b = base[metric][both].astype(float)
    change = 100 * (x - b) / b
    half = stats.t.ppf(0.975, len(change) - 1) * change.std(ddof=1) / len(change) ** 0.5
    return change.mean(), change.mean() - half, change.mean() + half


def test_against_cbba_matches_a_direct_computation(loss_study):
    runs, assignments = loss_study.runs, loss_study.assignments
    table = versus_baseline(runs, assignments, ["channel.loss.p"])
    assert list(table["protocol"]) == ["ed-cbba-digest"] * 2
    signature = allocation_signature(assignments)
    for _, row in table.iterrows():
        cell = runs[runs["channel.loss.p"] == row["channel.loss.p"]]
        base = cell[cell["protocol"] == "cbba"].set_index("replicate").sort_index()
        ours = cell[cell["protocol"] == "ed-cbba-digest"].set_index("replicate").sort_index()
        same = sum(
            signature[a] == signature[b] for a, b in zip(ours["run_id"], base["run_id"], strict=True)
        )
        assert row["worlds"] == 4 and row["same_allocation"] == same
        for metric in VERSUS_MEASURES:
            mean, low, high = _paired(ours, base, metric)
            assert row[f"{metric}_pct"] == pytest.approx(mean), metric
            assert row[f"{metric}_pct_low"] == pytest.approx(low), metric
            assert row[f"{metric}_pct_high"] == pytest.approx(high), metric
    lossless = table[table["channel.loss.p"] == 0.0].iloc[0]
    # On the ideal channel the digest protocol allocates as CBBA in every world.
    assert lossless["same_allocation"] == lossless["worlds"]
    assert lossless["frames_total_pct"] < 0 and lossless["broadcasts_total_pct"] < 0


def test_report_means_are_the_compare_means(loss_study, tmp_path):
    """REPORT's table and `edcbba compare` give the same numbers for the same names."""
    report = write_study_report(loss_study.folder, tmp_path).read_text()
    table = compare(loss_study.runs, "channel.loss.p,protocol", metrics=["frames", "frames_total"])
    for row in table.itertuples():
        assert f"{row.mean:.3g}" in report, (row.metric, row.mean)
    assert "agreed" in report and "/4 |" in report


def test_report_has_the_section(loss_study, tmp_path):
    report = write_study_report(loss_study.folder, tmp_path).read_text()
    assert "## Against CBBA on the same worlds" in report
    assert "same_allocation" in report


def test_no_baseline_no_section():
    runs = pd.DataFrame({"protocol": ["ed-cbba"], "run_id": ["a"], "replicate": [0]})
    assert versus_baseline(runs, pd.DataFrame(columns=["run_id", "agent", "order", "task",
                                                       "bid"]), []).empty  # fmt: skip


def test_reduction_percent_over_no_values_is_nan():
    # Nullable columns (as the store writes them) average to pd.NA over no values.
    none = pd.Series([], dtype="Int64")
    assert math.isnan(reduction_percent(none, pd.Series([3, 4], dtype="Int64")))
    assert math.isnan(reduction_percent(pd.Series([3, 4], dtype="Int64"), none))
    assert reduction_percent(pd.Series([4, 4], dtype="Int64"), pd.Series([3, 3])) == 25.0


def test_report_when_no_baseline_run_of_a_cell_agreed(loss_study, tmp_path):
    folder = tmp_path / "stalled"
    shutil.copytree(loss_study.folder, folder)
    runs = pd.read_parquet(folder / "runs.parquet")
    assert runs["broadcasts"].dtype == "Int64"
    stalled = (runs["protocol"] == "cbba") & (runs["channel.loss.p"] == 0.3)
    runs.loc[stalled, "converged"] = False
    upto = ["broadcasts", "frames", "frame_bytes", "convergence_round", "convergence_time_s"]
    runs.loc[stalled, upto] = pd.NA
    runs.to_parquet(folder / "runs.parquet")
    report = write_study_report(folder, tmp_path / "out").read_text()
    assert "## Against CBBA on the same worlds" in report
    table = versus_baseline(
        Results.load(folder).runs, loss_study.assignments, ["channel.loss.p"]
    ).set_index("channel.loss.p")
    # No CBBA run of the lossy cell agreed: no change up to agreement, none in time.
    assert math.isnan(table.loc[0.3, "frames_pct"])
    assert math.isnan(table.loc[0.3, "convergence_time_s_pct"])
    assert not math.isnan(table.loc[0.3, "frames_total_pct"])
    assert not math.isnan(table.loc[0.0, "frames_pct"])


@pytest.fixture(scope="module")
def protocol_study(tmp_path_factory):
    """A sweep over the protocol alone, on a lossy channel (not the paper's setting)."""
    root = tmp_path_factory.mktemp("protocols")
    path = root / "p.yaml"
    path.write_text(
        """
name: protocols-only
seed: 3
replicates: 3
world: {agents: {count: 6, placement: chained}, tasks: {count: 10}}
algorithm: {protocol: cbba, bundle_size: 2, max_rounds: 300}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.1}}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]
"""
    )
    out = root / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", "run", str(path), "--out", str(out), "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def test_protocol_only_report_has_bars(protocol_study, tmp_path):
    report = write_study_report(protocol_study, tmp_path).read_text()
    assert "None" not in report
    assert "one bar per protocol" in report
    figures = sorted((tmp_path / "figures").glob("*.png"))
    assert [f.name for f in figures] == ["study.png"]
    assert "![study.png](figures/study.png)" in report


def test_line_report_names_its_axis_and_keeps_its_figure(loss_study, tmp_path):
    report = write_study_report(loss_study.folder, tmp_path).read_text()
    assert "x axis `channel.loss.p`" in report
    assert (tmp_path / "figures" / "study.png").exists()


def test_key_labels():
    from analysis.study_figures import key_label

    assert key_label("channel.loss.p") == "loss probability p"
    assert key_label("world.agents.count") == "agents N_a"
    assert key_label("algorithm.bundle_size") == "bundle size K"
    assert key_label("channel.mac.cw_min") == "cw min"

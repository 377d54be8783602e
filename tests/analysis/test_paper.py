"""The paper study, scaled down: run, report, figures; and the recount of termination rules."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from analysis.results import Results, broadcasts_under_window, paired

ROOT = Path(__file__).parents[2]


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "edcbba", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("paper")
    spec = yaml.safe_load((ROOT / "scenarios" / "paper-ideal.yaml").read_text())
    spec.update(name="paper-smoke", replicates=2)
    spec["sweep"] = {
        "world.tasks.count": [20, 30],
        "world.agents.count": [5, 10],
        "algorithm.bundle_size": [1, 4],
        "algorithm.protocol": ["cbba", "ed-cbba"],
    }
    path = root / "paper-smoke.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = root / "out"
    proc = cli("run", str(path), "--out", str(out), "--workers", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return path, out


def test_report_writes_figures_and_table(small_study):
    _, out = small_study
    proc = cli("report", str(out))
    assert proc.returncode == 0, proc.stderr
    report = (out / "REPORT.md").read_text()
    assert "| K | paper max %" in report
    assert "to convergence" in report and "termination" in report
    assert "Closest to the paper's maxima" in report
    assert "How much the number of tasks matters" in report
    for name in (
        "fig3_broadcasts_per_round.png", "fig4-6_bundle_1.png", "fig4-6_bundle_4.png",
        "fig7_reduction_k4-8.png", "fig8_computation_time.png",
    ):  # fmt: skip
        assert (out / "figures" / name).stat().st_size > 10_000


def test_pairs_share_worlds_and_allocations(small_study):
    _, out = small_study
    results = Results.load(out)
    pairs = paired(results)
    assert len(pairs) == 2 * 2 * 2 * 2
    assert pairs["same_allocation"].all()
    assert (pairs["total_distance_m_a"] == pairs["total_distance_m_b"]).all()


def test_window_recount_reproduces_the_run_count(small_study):
    _, out = small_study
    results = Results.load(out)
    runs = results.runs
    # The runs ended after N_a quiet rounds: recounting with that window gives their total.
    for n_agents, group in runs.groupby("n_agents"):
        counted = broadcasts_under_window(results.rounds, int(n_agents))
        assert (counted[group["run_id"]].to_numpy() == group["broadcasts_total"].to_numpy()).all()
    # With w = 2 the run would end two rounds after the last change; CBBA sends N_a a round.
    short = broadcasts_under_window(results.rounds, 2)
    cbba = runs[runs["protocol"] == "cbba"]
    last_change = results.rounds[results.rounds["changed_agents"] > 0].groupby("run_id")["round"].max()
    expected = cbba["n_agents"].to_numpy() * (last_change[cbba["run_id"]].to_numpy() + 2)
    assert (short[cbba["run_id"]].to_numpy() == expected).all()


def test_show_draws_one_run(small_study, tmp_path):
    path, _ = small_study
    target = tmp_path / "run.png"
    proc = cli("show", str(path), "--replicate", "1", "--out", str(target))
    assert proc.returncode == 0, proc.stderr
    assert target.stat().st_size > 10_000


def test_show_writes_into_the_current_folder_by_default(small_study, tmp_path):
    path, _ = small_study
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", "show", str(path)],
        capture_output=True, text=True, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / f"{path.stem}-r0.png").exists()
    assert not path.with_name(f"{path.stem}-r0.png").exists()


def test_show_into_a_folder(small_study, tmp_path):
    path, _ = small_study
    proc = cli("show", str(path), "--replicate", "1", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / f"{path.stem}-r1.png").exists()


def test_report_on_a_folder_without_results_exits_2(tmp_path):
    proc = cli("report", str(tmp_path))
    assert proc.returncode == 2 and "runs.parquet" in proc.stderr


def test_show_rejects_a_bad_replicate(small_study):
    path, _ = small_study
    proc = cli("show", str(path), "--replicate", "9")
    assert proc.returncode == 2 and "--replicate" in proc.stderr

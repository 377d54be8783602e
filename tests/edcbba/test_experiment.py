"""Batches (:mod:`edcbba.experiment`): the same rows on every back end, loss-free resume after
SIGKILL, failures kept."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from edcbba import experiment
from edcbba.cli import app

BATCH = """
name: batch
seed: 5
replicates: {replicates}
world:
  agents: {{count: 8, placement: chained}}
  tasks: {{count: 12}}
algorithm: {{protocol: cbba, bundle_size: 2}}
channel: {{range_m: 10, loss: {{model: bernoulli, p: 0.2}}}}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
"""

TABLES = ("runs", "assignments", "worlds", "rounds")


def cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "edcbba", *args], capture_output=True, text=True, **kwargs
    )


def read(folder: Path) -> dict[str, pd.DataFrame]:
    frames = {name: pd.read_parquet(folder / f"{name}.parquet") for name in TABLES}
    frames["runs"] = frames["runs"].drop(columns=["wall_time_s"])
    return frames


def assert_same(a: dict[str, pd.DataFrame], b: dict[str, pd.DataFrame]) -> None:
    for name in TABLES:
        pd.testing.assert_frame_equal(a[name], b[name], check_dtype=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("batch")
    path = root / "batch.yaml"
    path.write_text(BATCH.format(replicates=6))
    proc = cli("run", str(path), "--out", str(root / "ref"), "--workers", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return path, read(root / "ref")


def test_local_dask_cluster_gives_identical_rows(reference, tmp_path):
    path, ref = reference
    proc = cli(
        "run", str(path), "--out", str(tmp_path / "dask"), "--scheduler", "local",
        "--workers", "2", "--quiet",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "Dask scheduler local" in proc.stdout
    assert_same(read(tmp_path / "dask"), ref)


def test_local_processes_give_identical_rows(reference, tmp_path):
    path, ref = reference
    proc = cli("run", str(path), "--out", str(tmp_path / "procs"), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert_same(read(tmp_path / "procs"), ref)


def test_resume_skips_stored_runs_and_duplicates_nothing(reference, tmp_path):
    path, ref = reference
    out = tmp_path / "again"
    assert cli("run", str(path), "--out", str(out), "--workers", "1", "--quiet").returncode == 0
    parts = sorted((out / "parts").iterdir())
    proc = cli("run", str(path), "--out", str(out), "--workers", "1", "--quiet")
    assert proc.returncode == 0
    assert "12 of 12 runs already stored" in proc.stdout
    assert sorted((out / "parts").iterdir()) == parts
    assert_same(read(out), ref)


def test_killed_batch_resumes_with_every_run_exactly_once(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(BATCH.format(replicates=150))
    uninterrupted = tmp_path / "whole"
    proc = cli("run", str(path), "--out", str(uninterrupted), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr

    out = tmp_path / "killed"
    victim = subprocess.Popen(
        [sys.executable, "-m", "edcbba", "run", str(path), "--out", str(out), "--workers", "2",
         "--quiet"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        parts = list((out / "parts").glob("runs-*.parquet")) if (out / "parts").exists() else []
        if len(parts) >= 3:
            break
        time.sleep(0.05)
    os.killpg(victim.pid, signal.SIGKILL)
    victim.wait()
    assert victim.returncode == -signal.SIGKILL
    stored = sum(len(pd.read_parquet(p)) for p in (out / "parts").glob("runs-*.parquet"))
    assert 0 < stored < 300, "the kill should land mid-batch"

    proc = cli("run", str(out.parent / "long.yaml"), "--out", str(out), "--workers", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert f"resuming: {stored} of 300" in proc.stdout
    resumed = read(out)
    assert resumed["runs"]["run_id"].is_unique and len(resumed["runs"]) == 300
    assert_same(resumed, read(uninterrupted))


def test_changed_scenario_is_refused_unless_forced(reference, tmp_path):
    path, _ = reference
    out = tmp_path / "store"
    assert cli("run", str(path), "--out", str(out), "--workers", "1", "--quiet").returncode == 0
    before = (out / "runs.parquet").read_bytes()
    changed = tmp_path / "changed.yaml"
    changed.write_text(BATCH.format(replicates=6).replace("p: 0.2", "p: 0.3"))
    proc = cli("run", str(changed), "--out", str(out), "--workers", "1", "--quiet")
    assert proc.returncode == 2
    assert "different scenario" in proc.stderr and "channel.loss.p" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert (out / "runs.parquet").read_bytes() == before
    proc = cli("run", str(changed), "--out", str(out), "--workers", "1", "--quiet", "--force")
    assert proc.returncode == 0, proc.stderr
    aside = list(tmp_path.glob("store.superseded-*"))
    assert len(aside) == 1 and (aside[0] / "runs.parquet").read_bytes() == before
    assert (pd.read_parquet(out / "runs.parquet")["loss_p"] == 0.3).all()


def test_a_failing_run_is_recorded_and_the_batch_goes_on(reference, tmp_path, monkeypatch):
    path, ref = reference
    real = experiment.run_one

    def flaky(spec):
        if spec.replicate == 2:
            raise RuntimeError("injected failure")
        return real(spec)

    monkeypatch.setattr(experiment, "run_one", flaky)
    out = tmp_path / "flaky"
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert "(2 failed)" in result.output
    runs = pd.read_parquet(out / "runs.parquet")
    failed = runs[runs["error"].notna()]
    assert len(runs) == 12 and len(failed) == 2
    assert set(failed["replicate"]) == {2}
    assert failed["error"].str.contains("injected failure").all()
    assert failed["converged"].isna().all()

    # The failed runs are tried again on resume; the rest are not re-run.
    monkeypatch.setattr(experiment, "run_one", real)
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0
    assert "resuming: 10 of 12" in result.output
    assert_same(read(out), ref)

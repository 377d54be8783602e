"""Batches (:mod:`edcbba.experiment`): the same rows on every back end, loss-free resume after
SIGKILL, failures kept; and every swept protocol on one world for ``edcbba show``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from edcbba import experiment
from edcbba.run import RunSpec, run_one
from edcbba.scenario import parse_scenario
from edcbba_cli.app import app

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
    assert result.exit_code == 1, result.output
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


SHOWN = """
name: shown
seed: 11
replicates: 3
world:
  agents: {count: 6, placement: chained}
  tasks: {count: 9}
algorithm: {protocol: cbba, bundle_size: 2}
channel: {range_m: 10}
sweep:
  algorithm.bundle_size: [1, 3]
  algorithm.protocol: [ed-cbba, cbba]
"""


def test_same_world_runs_give_every_protocol_the_same_world():
    sc = parse_scenario(SHOWN)
    points = sc.run_settings()
    point = next(n for n, (swept, _) in enumerate(points) if swept["algorithm.bundle_size"] == 3)
    outcomes = experiment.same_world_runs(sc, point, replicate=2)
    assert list(outcomes) == ["ed-cbba", "cbba"]
    worlds = [outcome.world for outcome in outcomes.values()]
    links = [sorted(outcome.graph.edges()) for outcome in outcomes.values()]
    for world in worlds[1:]:
        np.testing.assert_array_equal(world.agent_positions_m, worlds[0].agent_positions_m)
        np.testing.assert_array_equal(world.task_positions_m, worlds[0].task_positions_m)
    assert links[0] == links[1]
    # Each protocol's run is the one the batch would make of that world.
    for protocol, outcome in outcomes.items():
        assert all(len(s.bundle) <= 3 for s in outcome.states)
        resolved = next(
            r for swept, r in points
            if swept == {"algorithm.bundle_size": 3, "algorithm.protocol": protocol}
        )  # fmt: skip
        row = run_one(RunSpec(resolved, 2)).run
        assert row["convergence_round"] == outcome.log.convergence_round
        assert row["n_agents"] == outcome.world.n_agents


def test_same_world_runs_without_a_protocol_sweep_run_the_named_protocol():
    sc = parse_scenario(SHOWN.replace("  algorithm.protocol: [ed-cbba, cbba]\n", ""))
    assert list(experiment.same_world_runs(sc, 0, 0)) == ["cbba"]


@pytest.mark.parametrize(("point", "replicate"), [(2, 0), (-1, 0), (0, 3), (0, -1)])
def test_same_world_runs_reject_an_index_out_of_range(point, replicate):
    sc = parse_scenario(SHOWN.replace("  algorithm.protocol: [ed-cbba, cbba]\n", ""))
    with pytest.raises(IndexError):
        experiment.same_world_runs(sc, point, replicate)


def test_a_local_cluster_says_nothing_when_its_default_port_is_taken():
    """Another Dask cluster on the machine holds 8787: ours takes another port, silently."""
    import socket

    holder = socket.socket()
    try:
        holder.bind(("0.0.0.0", 8787))
        holder.listen()
    except OSError:
        pass  # already taken by something else: the same situation
    code = "from edcbba.experiment import DaskExecutor\nDaskExecutor('local', 1).close()\n"
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=120, check=True)  # fmt: skip
    finally:
        holder.close()
    assert "already in use" not in out.stderr

"""The command line (:mod:`edcbba_cli`): results files, identical results across workers, clean
errors, and no plotting library needed to run a batch."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import typer
from typer.testing import CliRunner

from edcbba_cli.app import app

SMALL = """
name: small
seed: 3
replicates: 3
world:
  agents: {count: 6, placement: chained, link_range_m: 10}
  tasks: {count: 8}
algorithm: {protocol: ed-cbba, bundle_size: 2}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.1}}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
  algorithm.bundle_size: [1, 2]
"""


def edcbba(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "edcbba", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    path = root / "small.yaml"
    path.write_text(SMALL)
    one = edcbba("run", str(path), "--out", str(root / "one"), "--workers", "1")
    two = edcbba("run", str(path), "--out", str(root / "two"), "--workers", "2")
    assert one.returncode == 0, one.stderr
    assert two.returncode == 0, two.stderr
    return root, one


def test_run_writes_every_table(small_runs):
    root, proc = small_runs
    out = root / "one"
    runs = pd.read_parquet(out / "runs.parquet")
    assert len(runs) == 2 * 2 * 3
    for column in (
        "run_id", "replicate", "protocol", "algorithm.protocol", "algorithm.bundle_size",
        "converged", "convergence_round", "broadcasts", "broadcasts_total", "bytes_sent",
        "drops_loss", "total_score", "total_distance_m", "conflicts", "diameter",
    ):
        assert column in runs.columns
    assert runs["run_id"].is_unique
    assignments = pd.read_parquet(out / "assignments.parquet")
    assert list(assignments.columns) == ["run_id", "agent", "order", "task", "bid", "start_s"]
    assert set(assignments["run_id"]) <= set(runs["run_id"])
    worlds = pd.read_parquet(out / "worlds.parquet")
    assert set(worlds["kind"]) == {"agent", "task"}
    assert (worlds.groupby("run_id").size() == 6 + 8).all()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seed"] == 3 and manifest["runs"] == 12 and manifest["version"]
    assert (out / "scenario.yaml").read_text() == SMALL
    assert "summary" in proc.stdout and "cbba" in proc.stdout


def test_same_results_whatever_the_number_of_workers(small_runs):
    root, _ = small_runs
    for table in ("runs", "assignments", "worlds", "rounds"):
        a = pd.read_parquet(root / "one" / f"{table}.parquet")
        b = pd.read_parquet(root / "two" / f"{table}.parquet")
        pd.testing.assert_frame_equal(
            a.drop(columns=["wall_time_s"], errors="ignore"),
            b.drop(columns=["wall_time_s"], errors="ignore"),
        )


def test_validate_counts_runs(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SMALL)
    proc = edcbba("validate", str(path))
    assert proc.returncode == 0
    assert "12 runs" in proc.stdout


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("world: {agents: {count: -3}}", "world.agents.count"),
        ("world: {agnts: {count: 3}}", "world.agnts"),
        ("algorithm: {bundle_size: 0}", "algorithm.bundle_size"),
        ("channel: {loss: {model: bernoulli, p: 1.5}}", "channel.loss.p"),
        ("world: [unclosed", "YAML"),
        ("world: {agents: {count: 3.5}}", "world.agents.count"),
    ],
)
@pytest.mark.parametrize("command", ["run", "validate"])
def test_bad_input_exits_2_with_one_clear_message(tmp_path, text, fragment, command):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    proc = edcbba(command, str(path), *(["--out", str(out)] if command == "run" else []))
    assert proc.returncode == 2
    assert fragment in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert not out.exists()


def test_missing_file_exits_2(tmp_path):
    proc = edcbba("run", str(tmp_path / "nope.yaml"))
    assert proc.returncode == 2
    assert "does not exist" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_input_leaves_earlier_results_alone(small_runs, tmp_path):
    root, _ = small_runs
    before = (root / "one" / "runs.parquet").read_bytes()
    bad = tmp_path / "bad.yaml"
    bad.write_text("algorithm: {bundle_size: -1}")
    proc = edcbba("run", str(bad), "--out", str(root / "one"))
    assert proc.returncode == 2
    assert (root / "one" / "runs.parquet").read_bytes() == before


def test_negative_workers_exit_2(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SMALL)
    proc = edcbba("run", str(path), "--workers", "-1", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "--workers" in proc.stderr


def test_python_m_edcbba_cli_is_the_same_command(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SMALL)
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba_cli", "validate", str(path)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == edcbba("validate", str(path)).stdout


def test_app_lists_its_commands_in_order():
    assert list(typer.main.get_command(app).commands) == [
        "validate", "run", "protocols", "report", "compare", "show", "animate", "trace",
    ]
    result = CliRunner().invoke(app, ["--help"])
    assert result.exit_code == 0 and "Simulate CBBA and ED-CBBA" in result.output


def test_version_option_prints_the_version_and_exits_0():
    from edcbba import __version__

    result = CliRunner().invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output == f"edcbba {__version__}\n"
    # Eager: it answers before any command or argument is looked at.
    assert CliRunner().invoke(app, ["--version", "run"]).exit_code == 0


# Runs the app with matplotlib and scipy made unimportable, as without the plot extra.
WITHOUT_PLOT = """
import sys
from importlib.abc import MetaPathFinder

class NoPlot(MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("matplotlib", "scipy"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, NoPlot())
from edcbba_cli.app import app
app(sys.argv[1:])
"""


def test_run_needs_no_plotting_library_and_report_says_it_does(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SMALL.replace("replicates: 3", "replicates: 1"))
    out = tmp_path / "out"
    argv = [sys.executable, "-c", WITHOUT_PLOT]
    proc = subprocess.run(
        [*argv, "run", str(path), "--out", str(out), "--workers", "1", "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "summary" in proc.stdout and (out / "runs.parquet").exists()
    proc = subprocess.run([*argv, "report", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "plotting extra (matplotlib missing)" in proc.stderr
    assert "Traceback" not in proc.stderr

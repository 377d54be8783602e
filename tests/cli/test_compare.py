"""``edcbba compare`` end to end on a tiny real batch: every format, the numbers, errors."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys

import pandas as pd
import pytest
from scipy import stats

TINY = """
name: tiny
seed: 3
replicates: 3
world:
  agents: {count: 5, placement: chained}
  tasks: {count: 6}
algorithm: {protocol: cbba, bundle_size: 2}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.1}}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
  algorithm.bundle_size: [1, 2]
"""


def edcbba(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "edcbba", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    (root / "tiny.yaml").write_text(TINY)
    proc = edcbba("run", str(root / "tiny.yaml"), "--out", str(root / "r"), "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    return root / "r"


def test_csv_numbers_match_a_direct_computation(folder):
    proc = edcbba("compare", str(folder), "--by", "protocol,algorithm.bundle_size",
                  "--baseline", "cbba", "--format", "csv")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(io.StringIO(proc.stdout))
    runs = pd.read_parquet(folder / "runs.parquet")
    assert len(table) == 4 * 4
    for _, row in table.iterrows():
        cell = runs[(runs["protocol"] == row["protocol"])
                    & (runs["algorithm.bundle_size"] == row["algorithm.bundle_size"])]  # fmt: skip
        values = cell[row["metric"]].dropna().astype(float)
        assert row["n"] == len(values) and row["mean"] == pytest.approx(values.mean())
        half = stats.t.ppf(0.975, len(values) - 1) * values.std() / math.sqrt(len(values))
        assert row["ci_high"] - row["ci_low"] == pytest.approx(2 * half, abs=1e-9)
        if row["protocol"] == "cbba":
            assert math.isnan(row["vs_baseline_pct"])
        elif row["metric"] == "frames":
            base = runs[(runs["protocol"] == "cbba")
                        & (runs["algorithm.bundle_size"] == row["algorithm.bundle_size"])]
            pairs = cell.merge(base, on="replicate", suffixes=("", "_b"))
            pct = 100 * (pairs["frames"] - pairs["frames_b"]) / pairs["frames_b"]
            assert row["vs_baseline_pct"] == pytest.approx(pct.astype(float).mean())


def test_formats_and_out(folder, tmp_path):
    args = ("compare", str(folder), "--by", "protocol", "--metrics", "frames")
    md = edcbba(*args).stdout.splitlines()
    assert md[0] == "| protocol | metric | n | mean | ci_low | ci_high |" and len(md) == 4
    records = json.loads(edcbba(*args, "--format", "json").stdout)
    assert [r["protocol"] for r in records] == ["cbba", "ed-cbba"] and records[0]["n"] == 6
    latex = edcbba(*args, "--format", "latex").stdout
    assert "\\begin{tabular}" in latex and "ci\\_low" in latex
    target = tmp_path / "t.csv"
    proc = edcbba(*args, "--format", "csv", "--out", str(target))
    assert proc.returncode == 0 and proc.stdout == ""
    assert target.read_text() == edcbba(*args, "--format", "csv").stdout


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--by", "nope"], "--by 'nope': not a column of runs; allowed: scenario, replicate"),
        (["--by", "protocol", "--metrics", "speed"], "--metrics 'speed': not a column of runs"),
        (["--by", "protocol", "--baseline", "zz"], "--baseline 'zz': no completed run of it"),
        (["--by", "protocol", "--format", "xml"], "--format = 'xml': allowed md, csv, latex, json"),
        ([], "--by: give one or more columns"),
    ],
)
def test_bad_options_exit_2_with_one_line(folder, extra, fragment):
    proc = edcbba("compare", str(folder), *extra)
    assert proc.returncode == 2
    assert fragment in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "Traceback" not in proc.stderr


def test_not_a_results_folder_exits_2(tmp_path):
    proc = edcbba("compare", str(tmp_path), "--by", "protocol")
    assert proc.returncode == 2 and f"{tmp_path}: not a results folder" in proc.stderr

"""The Python API: the same tables as ``edcbba run``, a folder it can resume, clean errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

import edcbba
from edcbba.scenario import ScenarioError
from edcbba.schema import OPTIONAL_TABLES, TABLES

TEXT = """
name: api
seed: 7
replicates: 2
world:
  agents: {count: 4, placement: chained}
  tasks: {count: 5}
algorithm: {protocol: cbba, bundle_size: 2}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.1}}
sweep:
  algorithm.protocol: [cbba, ed-cbba]
"""


def same_tables(results, folder: Path) -> None:
    assert results.frames is None and not (folder / "frames.parquet").exists()
    for name in (t for t in TABLES if t not in OPTIONAL_TABLES):
        got, want = getattr(results, name), pd.read_parquet(folder / f"{name}.parquet")
        if name == "runs":
            got, want = got.drop(columns="wall_time_s"), want.drop(columns="wall_time_s")
        pd.testing.assert_frame_equal(got, want)


@pytest.fixture(scope="module")
def cli_folder(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("api")
    (root / "api.yaml").write_text(TEXT)
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", "run", str(root / "api.yaml"), "--out",
         str(root / "cli"), "--workers", "1", "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return root


def test_a_dict_in_memory_gives_the_cli_tables(cli_folder):
    results = edcbba.run_scenario(yaml.safe_load(TEXT))
    assert results.folder is None
    same_tables(results, cli_folder / "cli")


def test_yaml_text_and_a_path_give_the_same_tables(cli_folder):
    same_tables(edcbba.run_scenario(TEXT), cli_folder / "cli")
    same_tables(edcbba.run_scenario(str(cli_folder / "api.yaml")), cli_folder / "cli")


def test_out_writes_the_folder_as_the_cli_does_and_resumes(cli_folder, tmp_path):
    out = tmp_path / "out"
    results = edcbba.run_scenario(cli_folder / "api.yaml", out=out)
    assert results.folder == out
    same_tables(results, cli_folder / "cli")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        p.name for p in (cli_folder / "cli").iterdir()
    )
    # The CLI resumes the folder the API wrote: nothing left to run.
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", "run", str(cli_folder / "api.yaml"), "--out", str(out),
         "--workers", "1", "--quiet"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0 and "resuming: 4 of 4 runs already stored" in proc.stdout
    same_tables(edcbba.load_results(out), cli_folder / "cli")


@pytest.mark.parametrize(
    ("scenario", "fragment"),
    [
        ({"name": "bad name!"}, "name"),
        ({**yaml.safe_load(TEXT), "replicates": -1}, "replicates"),
        ({**yaml.safe_load(TEXT), "colour": "red"}, "colour"),
        ({**yaml.safe_load(TEXT), "sweep": {"algorithm.nope": [1]}}, "nope"),
        ({"name": object()}, "cannot be written as YAML (cannot represent an object"),
        ("name: [unclosed", "not readable as YAML"),
        ("missing.yaml", "does not exist"),
        (42, "give a path, YAML text or a dict"),
    ],
)
def test_bad_scenarios_raise_scenario_error(scenario, fragment, capsys):
    with pytest.raises(ScenarioError) as caught:
        edcbba.run_scenario(scenario)
    assert fragment in str(caught.value)
    assert capsys.readouterr() == ("", "")


def test_load_results_names_a_folder_that_is_not_one(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        edcbba.load_results(tmp_path / "nowhere")
    with pytest.raises(ValueError, match=r"not a results folder \(no runs.parquet\)") as caught:
        edcbba.load_results(tmp_path)
    assert str(tmp_path) in str(caught.value) and "\n" not in str(caught.value)
    (tmp_path / "runs.parquet").write_text("not parquet")
    for name in ("assignments", "worlds", "rounds"):
        (tmp_path / f"{name}.parquet").write_text("")
    with pytest.raises(ValueError, match="runs.parquet cannot be read"):
        edcbba.load_results(tmp_path)


def test_results_compare_is_compare_on_runs(cli_folder):
    from edcbba.compare import compare

    results = edcbba.load_results(cli_folder / "cli")
    pd.testing.assert_frame_equal(
        results.compare("protocol", baseline="cbba"),
        compare(results.runs, "protocol", baseline="cbba"),
    )

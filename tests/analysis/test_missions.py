"""The mission report: chosen for mission runs; its numbers are the runs table's."""

from __future__ import annotations

import pandas as pd
import pytest

from analysis import missions
from analysis.report import write_report_for
from edcbba.api import run_scenario

SCENARIO = {
    "name": "mission-report",
    "seed": 9,
    "replicates": 3,
    "world": {
        "area_m": [200, 200],
        "agents": {"count": 5, "placement": "uniform", "speed_mps": 5.0},
        "tasks": {"count": 6, "duration_s": 2.0},
    },
    "algorithm": {"protocol": "cbba", "bundle_size": 2, "failure_timeout_s": 6.0},
    "channel": {"range_m": 150},
    "mission": {"duration_s": 60},
    "events": [{"kind": "task_arrivals", "rate_per_s": 0.1}],
    "sweep": {"algorithm.protocol": ["cbba", "ed-cbba"]},
}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("mission") / "r"
    run_scenario(SCENARIO, out=out)
    return out


def test_mission_runs_get_the_mission_report(folder):
    report = write_report_for(folder)
    text = report.read_text()
    assert text.startswith("# Mission study: `mission-report`")
    assert (folder / "figures" / "mission.png").is_file()
    assert "## Against CBBA on the same worlds" in text


def test_its_means_and_frames_per_event_are_the_runs_tables(folder):
    runs = pd.read_parquet(folder / "runs.parquet")
    table = missions.summary(missions.with_frames_per_event(runs), ["protocol"])
    for protocol, group in runs.groupby("protocol"):
        row = table.set_index("protocol").loc[protocol]
        assert row["reward_realised"] == pytest.approx(group["reward_realised"].mean())
        per_event = group["frames_total"] / (group["tasks_total"] + group["agents_failed"])
        assert row["frames_per_event"] == pytest.approx(per_event.astype(float).mean())
    assert not missions.is_mission(runs.assign(tasks_total=pd.NA))


def test_the_paired_change_is_against_cbba_on_the_same_world(folder):
    runs = pd.read_parquet(folder / "runs.parquet")
    table = missions.versus_cbba(runs, [])
    cell = table.set_index("protocol").loc["ed-cbba", "frames_total %"]
    pairs = runs.pivot_table(index="replicate", columns="protocol", values="frames_total")
    change = (100 * (pairs["ed-cbba"] - pairs["cbba"]) / pairs["cbba"]).mean()
    assert cell.startswith(f"{change:+.1f}")

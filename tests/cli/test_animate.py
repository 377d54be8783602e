"""``edcbba animate``: one frame per round; the round observer changes nothing."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from edcbba.replay import replay
from edcbba.scenario import load_scenario
from edcbba.simulate import simulate
from edcbba.spec import RunSpec
from edcbba_cli.app import app

SCENARIO = """
name: animate-smoke
seed: 5
replicates: 2
world: {agents: {count: 6, placement: chained}, tasks: {count: 8}}
algorithm: {protocol: ed-cbba, bundle_size: 2, max_rounds: 200}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.2}}
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "a.yaml"
    path.write_text(SCENARIO)
    return path


def _spec(path, replicate=1):
    sc, _ = load_scenario(path)
    (_, resolved), *_ = sc.run_settings()
    return RunSpec(resolved, replicate)


def test_the_gif_has_one_frame_per_round(scenario, tmp_path):
    out = tmp_path / "run.gif"
    result = CliRunner().invoke(app, ["animate", str(scenario), "--replicate", "1",
                                      "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    outcome = simulate(_spec(scenario))
    with Image.open(out) as gif:
        assert gif.n_frames == len(outcome.log.entries) == outcome.log.rounds + 1


def test_the_round_observer_changes_nothing(scenario):
    spec = _spec(scenario)
    plain = simulate(spec)
    seen = []
    observed = simulate(spec, on_round=lambda r, team: seen.append(r))
    assert seen == list(range(plain.log.rounds + 1))
    assert observed.log == plain.log and observed.channel == plain.channel
    assert [s.path for s in observed.states] == [s.path for s in plain.states]


def test_replay_frames_match_the_log(scenario):
    spec = _spec(scenario)
    run = replay(spec)
    log = simulate(spec).log
    assert len(run.paths) == len(run.frames) == len(log.entries)
    for frames, entry in zip(run.frames, log.entries, strict=True):
        assert frames.kinds.count("full") == entry.broadcasts
    assert any(frames.lost for frames in run.frames)  # p = 0.2: some frames are lost
    assert run.paths[-1] == [s.path for s in simulate(spec).states]


@pytest.mark.parametrize(
    ("args", "shown"),
    [
        (["--out", "x.png"], "--out"),
        (["--out", "x.gif", "--replicate", "7"], "--replicate"),
        (["--out", "x.gif", "--point", "3"], "--point"),
        (["--out", "no/such/folder/x.gif"], "does not exist"),
        (["--out", "x.gif", "--fps", "0"], "--fps"),
    ],
)
def test_bad_input_exits_2(scenario, tmp_path, args, shown):
    result = CliRunner().invoke(app, ["animate", str(scenario), *args])
    assert result.exit_code == 2 and shown in result.output


@pytest.mark.skipif(shutil.which("ffmpeg") is not None, reason="ffmpeg is installed")
def test_mp4_without_ffmpeg_names_it(scenario, tmp_path):
    result = CliRunner().invoke(app, ["animate", str(scenario), "--out", str(tmp_path / "a.mp4")])
    assert result.exit_code == 2 and "ffmpeg" in result.output


def test_async_runs_are_drawn_in_slices_of_round_s(tmp_path):
    path = tmp_path / "async.yaml"
    path.write_text(SCENARIO.replace("max_rounds: 200", "max_rounds: 200, mode: async, "
                                     "min_interval_s: 0.05, termination: quiet"))  # fmt: skip
    spec = _spec(path)
    log = simulate(spec).log
    run = replay(spec)
    assert len(run.paths) == len(log.entries)
    for frames, entry in zip(run.frames, log.entries, strict=True):
        assert frames.kinds.count("full") == entry.broadcasts
    assert run.paths[-1] == [s.path for s in simulate(spec).states]
    out = tmp_path / "async.gif"
    result = CliRunner().invoke(app, ["animate", str(path), "--replicate", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    with Image.open(out) as gif:
        assert gif.n_frames == len(log.entries)


MISSION = """
name: animate-mission
seed: 8
world:
  area_m: [200, 200]
  agents: {count: 4, placement: uniform, speed_mps: 6.0}
  tasks: {count: 5, duration_s: 2.0}
algorithm: {protocol: ed-cbba, bundle_size: 2, failure_timeout_s: 6.0}
channel: {range_m: 120}
mission: {duration_s: 24}
events:
  - {at_s: 8, kind: task_arrival, count: 2}
  - {at_s: 10, kind: agent_failure, agents: [1]}
"""


def test_a_mission_is_replayed_with_its_agents_moving_and_its_tasks_changing(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(MISSION)
    run = replay(_spec(path, replicate=0))
    outcome = simulate(_spec(path, replicate=0))
    mission = outcome.mission
    assert len(run.positions) == len(run.paths) == len(outcome.log.entries)
    for r, positions in enumerate(run.positions):
        # Live agents are where the mission had them at the round's start.
        live = run.live[r]
        expected = mission.positions_at(r * 1.0)[live]
        assert (positions[live] == expected).all()
    assert not run.live[-1][1] and run.live[0][1]  # agent 1 crashed at 10 s
    assert (run.task_status[0][5:] == 0).all() and (run.task_status[9][5:] >= 1).all()
    done = ~np.isnan(mission.record.completed_s)
    assert ((run.task_status[-1] == 3) == done).all()
    out = tmp_path / "m.gif"
    result = CliRunner().invoke(app, ["animate", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    with Image.open(out) as gif:
        assert gif.n_frames == len(run.paths)
    picture = tmp_path / "m.png"
    result = CliRunner().invoke(app, ["show", str(path), "--out", str(picture)])
    assert result.exit_code == 0, result.output
    with Image.open(picture) as image:
        assert image.width > 500


def test_a_mission_batch_prints_the_mission_summary(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(MISSION)
    result = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "r")])
    assert result.exit_code == 0, result.output
    assert "reward" in result.output and "served" in result.output
    assert (tmp_path / "r" / "tasks.parquet").is_file()
    assert (tmp_path / "r" / "events.parquet").is_file()

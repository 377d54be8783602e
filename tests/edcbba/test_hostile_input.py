"""Hostile and careless scenario files: each ends in one line, exit 2, quickly, in bounded memory.

The cases that once hung, ate gigabytes or printed a traceback run ``python -m edcbba``
in a child process limited to 2 GiB of address space and a timeout; the others go
through the typer app in this process.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from edcbba.scenario import ScenarioError, parse_scenario
from edcbba_cli.app import app

BASE = """\
name: hostile
seed: 1
replicates: 2
world:
  area_m: [100, 100]
  agents: {count: 4, placement: chained, link_range_m: 10}
  tasks: {count: 6}
algorithm: {protocol: ed-cbba, bundle_size: 2, max_rounds: 50}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.1}}
"""

GIB = 1 << 30
ROOT = Path(__file__).resolve().parents[2]
SECONDS = 10.0


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (2 * GIB, 2 * GIB))


def edcbba(*args: str, cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    """``python -m edcbba ARGS`` in a child limited to 2 GiB, timed."""
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "edcbba", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=60,
        preexec_fn=_limit_memory,
        # This tree's packages, whatever the child's working folder.
        env={
            **os.environ,
            "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        },
    )
    return done, time.perf_counter() - started


def assert_one_line_error(code: int, stderr: str, *fragments: str) -> str:
    assert code == 2, stderr
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr[:2000]
    line = lines[0]
    assert line.startswith("error: ")
    assert len(line) < 2500, len(line)
    for fragment in fragments:
        assert fragment in line, line
    return line


def bomb(levels: int, width: int = 9) -> str:
    rows = ["a0: &a0 [" + ", ".join(["xxxxxxxx"] * width) + "]"]
    for n in range(1, levels):
        rows.append(f"a{n}: &a{n} [" + ", ".join([f"*a{n - 1}"] * width) + "]")
    return "\n".join(rows) + f"\nname: *a{levels - 1}\n"


# Cases that used to hang, exhaust memory or raise: run in a child process.
SLOW_CASES = {
    "anchor bomb, 9 levels": (bomb(9), ["alias"]),
    "anchor bomb, 6 levels": (bomb(6), ["alias"]),
    "a billion replicates": (
        BASE.replace("replicates: 2", "replicates: 1000000000"),
        ["replicates", "1000000000"],
    ),
    "a 10^12-point sweep": (
        BASE
        + "sweep:\n"
        + "".join(
            f"  algorithm.max_rounds: [{', '.join(str(n + 1) for n in range(1000))}]\n"
            if k == 0
            else f"  world.tasks.count: [{', '.join(str(n + 1) for n in range(1000))}]\n"
            if k == 1
            else f"  world.agents.count: [{', '.join(str(n + 1) for n in range(1000))}]\n"
            for k in range(3)
        )
        + "  algorithm.bundle_size: ["
        + ", ".join(str(n + 1) for n in range(1000))
        + "]\n",
        ["sweep points", "1000000000000"],
    ),
    "ten million agents": (
        BASE.replace("count: 4,", "count: 10000000,"),
        ["world.agents.count", "10000000", "less than or equal to 2000"],
    ),
    "a billion agents": (
        BASE.replace("count: 4,", "count: 1000000000,"),
        ["world.agents.count", "1000000000"],
    ),
    "agents 10^30": (
        BASE.replace("count: 4,", "count: 1000000000000000000000000000000,"),
        ["world.agents.count"],
    ),
    "seed 10^30": (
        BASE.replace("seed: 1", "seed: 1000000000000000000000000000000"),
        ["seed", "9223372036854775807"],
    ),
    "a million-element sweep list": (
        BASE + "sweep:\n  channel.loss.p: [" + ", ".join(["0.1"] * 200_000) + "]\n",
        ["values"],
    ),
    "agents x tasks too many": (
        BASE.replace("count: 4,", "count: 2000,").replace("count: 6", "count: 100000"),
        ["world.agents.count x world.tasks.count", "200000000", "10000000"],
    ),
    "file over 1 MiB": (BASE + "#" + "x" * (1 << 20) + "\n", ["larger than the limit"]),
    "deep nesting": ("name: " + "[" * 5000 + "]" * 5000 + "\n", ["nesting"]),
}


@pytest.mark.parametrize("case", list(SLOW_CASES), ids=list(SLOW_CASES))
def test_expensive_input_is_refused_fast_in_bounded_memory(case, tmp_path):
    text, fragments = SLOW_CASES[case]
    path = tmp_path / "s.yaml"
    path.write_text(text)
    done, seconds = edcbba("validate", str(path), cwd=tmp_path)
    assert_one_line_error(done.returncode, done.stderr, *fragments)
    assert seconds < SECONDS


def test_run_refuses_a_billion_agents_without_storing_failed_runs(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(BASE.replace("count: 4,", "count: 1000000000,"))
    done, seconds = edcbba("run", str(path), "--workers", "1", "--quiet", cwd=tmp_path)
    assert_one_line_error(done.returncode, done.stderr, "world.agents.count")
    assert seconds < SECONDS
    assert not (tmp_path / "results").exists()


def test_a_small_bomb_is_not_echoed(tmp_path):
    """Five levels would expand to 9^5 values: refused, and nothing of it echoed."""
    path = tmp_path / "s.yaml"
    path.write_text(bomb(5))
    done, _ = edcbba("validate", str(path), cwd=tmp_path)
    line = assert_one_line_error(done.returncode, done.stderr)
    assert len(line) < 400


def test_name_cannot_leave_results(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "s.yaml"
    path.write_text(BASE.replace("name: hostile", "name: ../../x"))
    done, _ = edcbba("run", str(path), "--workers", "1", "--quiet", cwd=tmp_path / "sub")
    assert_one_line_error(done.returncode, done.stderr, "name", "'../../x'", "folder name")
    assert list(tmp_path.rglob("*.parquet")) == []


def cli(tmp_path: Path, text: str | bytes, *fragments: str, command: str = "validate") -> str:
    path = tmp_path / "s.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    result = CliRunner().invoke(app, [command, str(path)])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return assert_one_line_error(result.exit_code, result.stderr, *fragments)


SWEEP_MAC = """
channel: {range_m: 10, reception: unit_disk, mac: {kind: none, jitter_s: 0.5}}
sweep: {channel.mac.kind: [none, jitter, csma]}
"""

FOUND = {
    "area inf": (BASE.replace("[100, 100]", "[.inf, 50]"), ["world.area_m.0", "inf", "finite"]),
    "round_s inf": (
        BASE.replace("bundle_size: 2", "bundle_size: 2, round_s: .inf"),
        ["algorithm.round_s", "finite"],
    ),
    "discount nan": (
        BASE.replace("bundle_size: 2", "bundle_size: 2, discount_per_s: .nan"),
        ["algorithm.discount_per_s", "finite"],
    ),
    "speed inf": (
        BASE.replace("link_range_m: 10", "link_range_m: 10, speed_mps: .inf"),
        ["world.agents.speed_mps", "finite"],
    ),
    "position inf": (
        BASE.replace(
            "count: 4, placement: chained, link_range_m: 10",
            "count: 1, placement: explicit, positions: [[.inf, 1]]",
        ),
        ["world.agents.positions.0.0", "finite"],
    ),
    "loss p with gilbert_elliott": (
        BASE.replace("model: bernoulli, p: 0.1", "model: gilbert_elliott, p: 0.3"),
        ["channel.loss.p", "loss.model bernoulli"],
    ),
    "per-frame chain key with gilbert_elliott_time": (
        BASE.replace(
            "model: bernoulli, p: 0.1",
            "model: gilbert_elliott_time, mean_good_s: 8, mean_bad_s: 2, p_bad_to_good: 0.3",
        ),
        ["channel.loss.p_bad_to_good", "only loss.model gilbert_elliott reads it"],
    ),
    "period key with gilbert_elliott": (
        BASE.replace("model: bernoulli, p: 0.1", "model: gilbert_elliott, mean_bad_s: 2"),
        ["channel.loss.mean_bad_s", "loss.model gilbert_elliott_time"],
    ),
    "burst in packets with gilbert_elliott_time": (
        BASE.replace(
            "model: bernoulli, p: 0.1", "model: gilbert_elliott_time, mean_loss: 0.2, mean_burst: 4"
        ),
        ["channel.loss.mean_burst=4", "mean_burst_s (seconds)"],
    ),
    "jitter_s with csma": (
        BASE.replace("loss: {model: bernoulli, p: 0.1}", "mac: {kind: csma, jitter_s: 0.1}"),
        ["channel.mac.jitter_s", "mac.kind jitter"],
    ),
    "cw_min with jitter": (
        BASE.replace("loss: {model: bernoulli, p: 0.1}", "mac: {kind: jitter, cw_min: 7}"),
        ["channel.mac.cw_min", "mac.kind csma"],
    ),
    "802.15.4 key with csma": (
        BASE.replace("loss: {model: bernoulli, p: 0.1}", "mac: {kind: csma, min_be: 2}"),
        ["channel.mac.min_be", "csma_802154"],
    ),
    "phy at ideal": (
        BASE.replace("loss: {model: bernoulli, p: 0.1}", "phy: {exponent: 2.5}"),
        ["channel.phy.exponent", "reception sinr"],
    ),
    "interference range at ideal": (
        BASE.replace("range_m: 10,", "range_m: 10, interference_range_m: 20,"),
        ["channel.interference_range_m", "unit_disk"],
    ),
    "detection range without carrier sense": (
        BASE.replace("range_m: 10,", "range_m: 10, reception: unit_disk, detection_range_m: 20,"),
        ["channel.detection_range_m", "carrier sense"],
    ),
    "swept key no point reads": (
        BASE.replace("model: bernoulli, p: 0.1", "model: none") + "sweep: {channel.loss.p: [0.1]}",
        ["channel.loss.p is swept", "bernoulli"],
    ),
    "min_interval_s in sync": (
        BASE.replace("bundle_size: 2", "bundle_size: 2, min_interval_s: 0.1"),
        ["algorithm.min_interval_s", "algorithm.mode async"],
    ),
    "time_agents in async": (
        BASE.replace("bundle_size: 2", "bundle_size: 2, mode: async, time_agents: true"),
        ["algorithm.time_agents", "algorithm.mode sync"],
    ),
    "quiet_rounds with oracle": (
        BASE.replace("bundle_size: 2", "bundle_size: 2, termination: oracle, quiet_rounds: 3"),
        ["algorithm.quiet_rounds", "termination quiet"],
    ),
    "rounds with quiet": (
        BASE.replace("bundle_size: 2", "bundle_size: 2, rounds: 3"),
        ["algorithm.rounds", "termination rounds"],
    ),
    "link range with uniform": (
        BASE.replace("placement: chained", "placement: uniform"),
        ["world.agents.link_range_m", "placement chained"],
    ),
    "empty file": ("", ["empty scenario"]),
    "only a comment": ("# nothing\n", ["empty scenario"]),
    "empty mapping": ("{}\n", ["empty scenario"]),
    "duplicate key": (BASE + "seed: 2\n", ["'seed'", "twice", "line 10", "line 2"]),
    "duplicate nested key": (
        BASE.replace("tasks: {count: 6}", "tasks: {count: 6, count: 7}"),
        ["'count'", "twice", "line 7"],
    ),
    "name escapes": (BASE.replace("name: hostile", "name: ../../x"), ["name", "'../../x'"]),
    "name empty": (BASE.replace("name: hostile", "name: ''"), ["name", "''", "folder name"]),
    "name hidden": (BASE.replace("name: hostile", "name: .git"), ["name", "'.git'"]),
    "name too long": (BASE.replace("name: hostile", "name: " + "n" * 101), ["name", "100"]),
    "positions wrong length": (
        BASE.replace(
            "count: 4, placement: chained, link_range_m: 10",
            "count: 2, placement: explicit, positions: [[1, 1]]",
        ),
        ["world.agents.positions has 1 points but world.agents.count is 2"],
    ),
    "position outside": (
        BASE.replace(
            "tasks: {count: 6}", "tasks: {count: 1, placement: explicit, positions: [[500, 1]]}"
        ),
        ["world.tasks.positions[0] = [500.0, 1.0] lies outside"],
    ),
    "heartbeat period in the string": (
        BASE.replace("protocol: ed-cbba,", "protocol: 'ed-cbba-heartbeat(period_rounds=0)',"),
        ["algorithm.protocol", "period_rounds = 0"],
    ),
    "double star": (
        BASE.replace("protocol: ed-cbba,", """protocol: 'ed-cbba-heartbeat(**{"a": 1})',"""),
        ["algorithm.protocol", "'**' is not allowed"],
    ),
}


@pytest.mark.parametrize("case", list(FOUND), ids=list(FOUND))
def test_found_cases_end_in_one_line(case, tmp_path):
    text, fragments = FOUND[case]
    line = cli(tmp_path, text, *fragments)
    assert "{'" not in line or case in ("double star",), line  # never the whole section


def test_a_model_level_error_prints_no_section(tmp_path):
    line = cli(tmp_path, FOUND["positions wrong length"][0])
    assert "placement" not in line and "{" not in line


def test_params_error_still_names_params(tmp_path):
    text = BASE.replace(
        "protocol: ed-cbba,", "protocol: ed-cbba-heartbeat, params: {period_rounds: 0},"
    )
    cli(tmp_path, text, "algorithm.params", "period_rounds = 0")


MINE = {
    "not a mapping: list": ("- a\n- b\n", ["mapping", "list"]),
    "not a mapping: scalar": ("42\n", ["mapping", "int"]),
    "section not a mapping": (BASE.replace("tasks: {count: 6}", "tasks: 6"), ["world.tasks"]),
    "channel not a mapping": (BASE.replace("channel: {", "channelx: {"), ["channelx"]),
    "huge string": ("name: " + "x" * 900_000 + "\n", ["name", "..."]),
    "huge unknown key": (BASE + "? " + "k" * 500_000 + "\n: 1\n", ["unknown key", "..."]),
    "binary garbage": (bytes(range(256)) * 20, ["not UTF-8"]),
    "NUL bytes": (b"name: a\x00b\n", ["NUL"]),
    "sweep key a list": (BASE + "sweep: {[a, b]: [1]}\n", ["YAML"]),
    "sweep key an int": (BASE + "sweep: {1: [1]}\n", ["sweep"]),
    "sweep values not a list": (
        BASE + "sweep: {world.tasks.count: 5}\n",
        ["sweep.world.tasks.count", "list"],
    ),
    "sweep unknown key": (BASE + "sweep: {world.tasks.colour: [1]}\n", ["colour"]),
    "sweep bad value": (
        BASE + "sweep: {world.tasks.count: [3, -1]}\n",
        ["world.tasks.count", "-1", "world.tasks.count=-1"],
    ),
    "bool for int": (BASE.replace("count: 6", "count: true"), ["world.tasks.count", "True"]),
    "bool for float": (BASE.replace("[100, 100]", "[true, 100]"), ["world.area_m.0"]),
    "replicates 0": (BASE.replace("replicates: 2", "replicates: 0"), ["replicates", "0"]),
    "negative seed": (BASE.replace("seed: 1", "seed: -1"), ["seed", "-1"]),
    "float seed": (BASE.replace("seed: 1", "seed: 1.5"), ["seed", "1.5"]),
    "max_rounds 10^12": (
        BASE.replace("max_rounds: 50", "max_rounds: 1000000000000"),
        ["algorithm.max_rounds", "1000000"],
    ),
    "area 1e300": (BASE.replace("[100, 100]", "[1.0e+300, 100]"), ["world.area_m.0"]),
    "chain that never fits": (
        BASE.replace("[100, 100]", "[0.001, 0.001]"),
        ["world.agents.link_range_m", "too large"],
    ),
    "header_bytes 10^30": (
        BASE.replace("range_m: 10,", "range_m: 10, header_bytes: 1000000000000000000000000000000,"),
        ["channel.header_bytes"],
    ),
    "unknown protocol long": (
        BASE.replace("protocol: ed-cbba,", "protocol: " + "z" * 5000 + ","),
        ["algorithm.protocol", "..."],
    ),
    "protocol period true": (
        BASE.replace("protocol: ed-cbba,", "protocol: 'ed-cbba-heartbeat(period_rounds=True)',"),
        ["algorithm.protocol", "period_rounds = True"],
    ),
    "protocol period 10^30": (
        BASE.replace(
            "protocol: ed-cbba,",
            "protocol: ed-cbba-digest, params: {max_interval: 1000000000000000000000000000000},",
        ),
        ["algorithm.params", "max_interval", "1000000]"],
    ),
    "sweep points x positions": (
        BASE.replace(
            "count: 4, placement: chained, link_range_m: 10",
            "count: 400, placement: explicit, positions: [" + ", ".join(["[1, 1]"] * 400) + "]",
        )
        + "sweep: {algorithm.max_rounds: ["
        + ", ".join(str(n + 1) for n in range(3000))
        + "]}\n",
        ["3000 sweep points x 400 explicit positions", "1000000"],
    ),
    "recursive alias": ("name: &a [*a]\n", ["recursive alias"]),
    "tabs and junk": ("name: [\tunclosed\n", ["YAML", "line"]),
    "python tag": ("name: !!python/object/apply:os.system [echo hi]\n", ["YAML"]),
}


@pytest.mark.parametrize("case", list(MINE), ids=list(MINE))
def test_careless_input_ends_in_one_line(case, tmp_path):
    text, fragments = MINE[case]
    cli(tmp_path, text, *fragments)


def test_a_folder_or_a_missing_file(tmp_path):
    result = CliRunner().invoke(app, ["validate", str(tmp_path)])
    assert_one_line_error(result.exit_code, result.stderr, "folder")
    result = CliRunner().invoke(app, ["validate", str(tmp_path / "nope.yaml")])
    assert_one_line_error(result.exit_code, result.stderr, "does not exist")


@pytest.mark.parametrize(
    "text",
    [
        BASE.replace("channel: {range_m: 10, loss: {model: bernoulli, p: 0.1}}\n", SWEEP_MAC),
        BASE + "sweep: {channel.loss.model: [none, bernoulli]}\n",
        BASE.replace(
            "model: bernoulli, p: 0.1",
            "model: gilbert_elliott, p_good_to_bad: 0.1, mean_good_s: 8, mean_bad_s: 2",
        )
        + "sweep: {channel.loss.model: [gilbert_elliott, gilbert_elliott_time]}\n",
        BASE.replace("placement: chained", "placement: uniform")
        + "sweep: {world.agents.placement: [uniform, chained]}\n",
        BASE.replace("bundle_size: 2", "bundle_size: 2, termination: oracle, quiet_rounds: 3")
        + "sweep: {algorithm.termination: [oracle, quiet]}\n",
        BASE.replace("range_m: 10, loss: {model: bernoulli, p: 0.1}", "preset: wifi-6mbps"),
        BASE.replace("range_m: 10,", "range_m: 10, interference_range_m: 15,").replace(
            "loss: {model: bernoulli, p: 0.1}", "mac: {kind: csma}"
        ),
        BASE.replace("agents: {", "agents: &a {").replace("tasks: {count: 6}", "tasks: {count: 6}")
        + "sweep: {world.agents.count: [2, 3]}\n",
    ],
    ids=[
        "mac swept",
        "loss model swept",
        "both gilbert-elliott models swept",
        "placement swept",
        "termination swept",
        "preset",
        "interference as carrier-sense range",
        "an anchor",
    ],
)
def test_a_key_read_by_some_run_is_valid(text):
    parse_scenario(text)


def test_run_settings_unchanged_for_a_real_sweep():
    sc = parse_scenario(BASE + "sweep: {world.agents.count: [3, 5], algorithm.bundle_size: [1, 2]}")
    points = sc.run_settings()
    assert [swept for swept, _ in points] == [
        {"world.agents.count": a, "algorithm.bundle_size": k} for a in (3, 5) for k in (1, 2)
    ]
    assert sc.n_runs == 8 and sc.n_points == 4
    assert [r.world.agents.count for _, r in points] == [3, 3, 5, 5]


def test_sweep_errors_name_the_point():
    with pytest.raises(ScenarioError, match=r"world.agents.count=3000"):
        parse_scenario(BASE + "sweep: {world.agents.count: [3, 3000]}")

"""This project's CBBA against the public Python port of MIT-ACL's CBBA, side by side.

The same instance for both, on the paper's layout: 50 agents chained 10 m apart in a
100 m square, 250 tasks, K = 5, one agent and one task type, every window open from 0 to
10^4 s, no durations, speed 1 m/s, discount 0.05 per second (the port's time-window
score, which this project's windowed score reproduces: `tests/edcbba/test_cbba_port.py`).
Both run sync CBBA on the same unit-disk graph to the port's own stop (N_a rounds
without a change). Prints rounds, seconds per run and milliseconds per round of each,
their ratio, whether both reached the same paths, and this project's round on the same
layout with the paper's score. Each side is timed in this process after a warm-up run
(the port: one solve; it takes several seconds).

    python benchmarks/bench_port.py --port /path/to/CBBA-Python [--repeats 3]

The port is not a dependency: check out https://github.com/zehuilu/CBBA-Python (the
validation used commit 269b14a) and give its folder.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from edcbba.experiment import expand
from edcbba.scenario import parse_scenario
from edcbba.simulate import simulate
from edcbba.world import chained_positions

N_AGENTS, N_TASKS, K, SIDE, LINK, DISCOUNT = 50, 250, 5, 100.0, 10.0, 0.05
OPEN = [0.0, 1.0e4]


def instance(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    agents = chained_positions(N_AGENTS, (SIDE, SIDE), LINK, rng)
    tasks = rng.uniform(0.0, SIDE, (N_TASKS, 2))
    return {"agents": agents.tolist(), "tasks": tasks.tolist()}


def scenario(inst: dict, windowed: bool) -> dict:
    agents = {"count": N_AGENTS, "placement": "explicit", "positions": inst["agents"]}
    tasks = {"count": N_TASKS, "placement": "explicit", "positions": inst["tasks"]}
    world = {"area_m": [SIDE, SIDE], "agents": agents, "tasks": tasks}
    if windowed:
        agents.update(types="quad", speed_mps=1.0)
        tasks.update(types="track", window_s=OPEN, duration_s=0.0)
        world["compatibility"] = {"quad": ["track"]}
    return {
        "name": "port-side-by-side",
        "world": world,
        "algorithm": {"protocol": "cbba", "mode": "sync", "bundle_size": K,
                      "discount_per_s": DISCOUNT, "termination": "quiet",
                      "quiet_rounds": N_AGENTS},
        "channel": {"range_m": LINK, "loss": {"model": "none"}},
    }  # fmt: skip


def run_here(inst: dict, windowed: bool):
    spec = expand(parse_scenario(yaml.safe_dump(scenario(inst, windowed))))[0]
    started = time.perf_counter()
    out = simulate(spec)
    return time.perf_counter() - started, out.log.rounds, [s.path for s in out.states]


def run_port(port: Path, inst: dict):
    sys.path.insert(0, str(port / "lib"))
    from Agent import Agent  # noqa: PLC0415 - the port's own modules, from its folder
    from CBBA import CBBA  # noqa: PLC0415
    from Task import Task  # noqa: PLC0415
    from WorldInfo import WorldInfo  # noqa: PLC0415

    positions = np.asarray(inst["agents"])
    d = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
    adjacency = d <= LINK
    np.fill_diagonal(adjacency, False)
    config = {
        "AGENT_TYPES": ["quad", "car"],  # the port scores these two types only
        "TASK_TYPES": ["track", "rescue"],
        "TRACK_DEFAULT": {"START_TIME": OPEN[0], "END_TIME": OPEN[1], "DURATION": 0},
        "RESCUE_DEFAULT": {"START_TIME": OPEN[0], "END_TIME": OPEN[1], "DURATION": 0},
    }

    class Counted(CBBA):
        rounds = 0

        def settings(self, *args, **kwargs):
            super().settings(*args, **kwargs)
            self.graph = adjacency.astype(int).tolist()

        def communicate(self, *args, **kwargs):
            self.rounds += 1
            return super().communicate(*args, **kwargs)

    solver = Counted(config)
    solver.compatibility_mat = [[1, 0], [0, 1]]  # quads serve track tasks
    agents = [Agent(agent_id=i, agent_type=0, availability=0.0, x=x, y=y, z=0.0,
                    nom_velocity=1.0) for i, (x, y) in enumerate(inst["agents"])]  # fmt: skip
    tasks = [Task(task_id=j, task_type=0, task_value=100.0, start_time=OPEN[0],
                  end_time=OPEN[1], duration=0.0, discount=DISCOUNT, x=x, y=y, z=0.0)
             for j, (x, y) in enumerate(inst["tasks"])]  # fmt: skip
    world = WorldInfo([0, SIDE], [0, SIDE], [0, 0])
    started = time.perf_counter()
    paths, _ = solver.solve(agents, tasks, world, K, True)
    return time.perf_counter() - started, solver.rounds, paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=Path, required=True, help="a CBBA-Python checkout")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    inst = instance(args.seed)
    rows = {}
    for name, fn in (
        ("port, time windows", lambda: run_port(args.port, inst)),
        ("here, time windows", lambda: run_here(inst, windowed=True)),
        ("here, paper's score", lambda: run_here(inst, windowed=False)),
    ):
        fn()  # warm-up: imports, compiled loops, caches
        runs = [fn() for _ in range(args.repeats)]
        wall = statistics.median(r[0] for r in runs)
        rows[name] = (wall, runs[0][1], runs[0][2])
    print(f"{N_AGENTS} agents chained {LINK:g} m, {N_TASKS} tasks, K = {K}, sync CBBA to "
          f"{N_AGENTS} quiet rounds; medians of {args.repeats} runs")  # fmt: skip
    print(f"{'':20} {'rounds':>6} {'s/run':>8} {'ms/round':>9} {'port/this':>10}")
    port_round = rows["port, time windows"][0] / rows["port, time windows"][1]
    for name, (wall, rounds, _) in rows.items():
        per_round = wall / rounds
        print(f"{name:20} {rounds:6d} {wall:8.3f} {1000 * per_round:9.2f} "
              f"{port_round / per_round:10.1f}")  # fmt: skip
    same = rows["port, time windows"][2] == rows["here, time windows"][2]
    print(f"same paths as the port (time windows): {same}")


if __name__ == "__main__":
    main()

"""Allocations of the public Python port of MIT-ACL's CBBA on shared instances.

Run offline, by hand, against a checkout of https://github.com/zehuilu/CBBA-Python
(the reference was made at commit 269b14a); it writes ``reference.json`` beside this
file, which ``tests/edcbba/test_cbba_port.py`` reads. The port is used as a library,
with two settings its ``solve`` has no argument for: the communication graph (a unit
disk graph, multi-hop, instead of its fully connected one) and the compatibility
matrix. Instances have two agent types (``quad``, ``car``: the port scores only these)
and two task types, per-agent speeds and availability, per-task values, durations and
time windows.

    python validation/cbba_python/make_reference.py --port /path/to/CBBA-Python
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
AGENT_TYPES = ["quad", "car"]
TASK_TYPES = ["track", "rescue"]
#: (agents, tasks, K, compatibility of quad); cars serve rescue tasks only.
SHAPES = [
    (4, 8, 3, ["track", "rescue"]),
    (5, 10, 3, ["track"]),
    (6, 12, 3, ["track", "rescue"]),
    (6, 12, 4, ["track"]),
    (8, 16, 3, ["track", "rescue"]),
    (8, 16, 4, ["track", "rescue"]),
    (5, 15, 5, ["track", "rescue"]),
    (7, 14, 2, ["track"]),
    (10, 20, 3, ["track", "rescue"]),
    (10, 24, 4, ["track"]),
    (6, 18, 5, ["track", "rescue"]),
    (9, 18, 3, ["track", "rescue"]),
]


def _graph(positions: np.ndarray, range_m: float) -> np.ndarray:
    d = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
    adjacency = d <= range_m
    np.fill_diagonal(adjacency, False)
    return adjacency


def _hops(adjacency: np.ndarray) -> int | None:
    """The graph's diameter in hops (None: disconnected)."""
    n = adjacency.shape[0]
    worst = 0
    for s in range(n):
        seen, frontier, depth = {s}, [s], 0
        while frontier:
            nxt = [b for a in frontier for b in np.flatnonzero(adjacency[a]) if b not in seen]
            seen.update(nxt)
            frontier = list(dict.fromkeys(nxt))
            depth += 1 if frontier else 0
        if len(seen) < n:
            return None
        worst = max(worst, depth)
    return worst


def instance(seed: int, shape) -> dict:
    """A random instance on a connected unit disk graph of diameter 2 or more."""
    n_agents, n_tasks, bundle_size, quad_serves = shape
    rng = np.random.default_rng(seed)
    range_m = 35.0
    while True:
        agents = rng.uniform(0, 100, (n_agents, 2))
        hops = _hops(_graph(agents, range_m))
        if hops is not None and hops >= 2:
            break
    agent_types = [AGENT_TYPES[int(t)] for t in rng.integers(0, 2, n_agents)]
    agent_types[0], agent_types[1] = "quad", "car"
    task_types = [TASK_TYPES[int(t)] for t in rng.integers(0, 2, n_tasks)]
    task_types[0], task_types[1] = "track", "rescue"
    start = rng.uniform(0, 60, n_tasks)
    return {
        "seed": seed,
        "range_m": range_m,
        "hops": hops,
        "bundle_size": bundle_size,
        "discount_per_s": 0.05,
        "agents": {
            "positions": agents.round(3).tolist(),
            "types": agent_types,
            "speed_mps": rng.uniform(1, 4, n_agents).round(3).tolist(),
            "available_s": rng.uniform(0, 10, n_agents).round(3).tolist(),
        },
        "tasks": {
            "positions": rng.uniform(0, 100, (n_tasks, 2)).round(3).tolist(),
            "types": task_types,
            "value": rng.uniform(50, 150, n_tasks).round(3).tolist(),
            "duration_s": rng.uniform(2, 10, n_tasks).round(3).tolist(),
            "window_s": np.column_stack([start, start + rng.uniform(20, 120, n_tasks)])
            .round(3)
            .tolist(),
        },
        "compatibility": {"quad": quad_serves, "car": ["rescue"]},
    }


def run_port(port: Path, inst: dict) -> dict:
    """The port's CBBA on ``inst``: paths, planned starts and total score."""
    sys.path.insert(0, str(port / "lib"))
    from Agent import Agent  # noqa: PLC0415 - the port's own modules, from its folder
    from CBBA import CBBA  # noqa: PLC0415
    from Task import Task  # noqa: PLC0415
    from WorldInfo import WorldInfo  # noqa: PLC0415

    agents, tasks = inst["agents"], inst["tasks"]
    config = {
        "AGENT_TYPES": AGENT_TYPES,
        "TASK_TYPES": TASK_TYPES,
        "TRACK_DEFAULT": {"START_TIME": 0, "END_TIME": 1000, "DURATION": 1},
        "RESCUE_DEFAULT": {"START_TIME": 0, "END_TIME": 1000, "DURATION": 1},
    }
    adjacency = _graph(np.asarray(agents["positions"]), inst["range_m"])

    class OnGraph(CBBA):
        def settings(self, *args, **kwargs):
            super().settings(*args, **kwargs)
            self.graph = adjacency.astype(int).tolist()

    solver = OnGraph(config)
    solver.compatibility_mat = [
        [int(t in inst["compatibility"].get(a, [])) for t in TASK_TYPES] for a in AGENT_TYPES
    ]
    agent_list = [
        Agent(agent_id=i, agent_type=AGENT_TYPES.index(agents["types"][i]),
              availability=agents["available_s"][i], x=x, y=y, z=0.0,
              nom_velocity=agents["speed_mps"][i])
        for i, (x, y) in enumerate(agents["positions"])
    ]  # fmt: skip
    task_list = [
        Task(task_id=j, task_type=TASK_TYPES.index(tasks["types"][j]),
             task_value=tasks["value"][j], start_time=tasks["window_s"][j][0],
             end_time=tasks["window_s"][j][1], duration=tasks["duration_s"][j],
             discount=inst["discount_per_s"], x=x, y=y, z=0.0)
        for j, (x, y) in enumerate(tasks["positions"])
    ]  # fmt: skip
    world = WorldInfo([0, 100], [0, 100], [0, 0])
    paths, times = solver.solve(agent_list, task_list, world, inst["bundle_size"], True)
    score = float(sum(s for row in solver.scores_list for s in row if s > -1))
    return {"paths": paths, "start_s": times, "total_score": score}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=Path, required=True, help="a CBBA-Python checkout")
    args = parser.parse_args()
    commit = subprocess.run(["git", "-C", str(args.port), "rev-parse", "HEAD"],
                            capture_output=True, text=True, check=False).stdout.strip()  # fmt: skip
    cases = []
    for seed, shape in enumerate(SHAPES):
        inst = instance(1000 + seed, shape)
        cases.append({"instance": inst, "port": run_port(args.port, inst)})
        print(f"instance {seed}: {shape[:3]}, {inst['hops']} hops, "
              f"score {cases[-1]['port']['total_score']:.2f}")  # fmt: skip
    out = {"port": "zehuilu/CBBA-Python", "commit": commit or "unknown", "cases": cases}
    (HERE / "reference.json").write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {HERE / 'reference.json'}")


if __name__ == "__main__":
    main()

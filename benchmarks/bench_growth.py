"""How a run's cost grows with the team: N_a = 25 ... 1000 agents, N_t = 2 N_a tasks.

CBBA, ED-CBBA and the loss-robust ed-cbba-digest to the quiet rule, sync rounds, ideal
channel, agents chained 10 m apart in a square of side 2 N_a m, K = 5. Prints rounds,
seconds per run, milliseconds per round, the peak resident memory of the process that
ran it and the run's own part of it (the peak above the process's after its imports;
each run in a fresh process, so that the peak is that run's; up to N_a = 200 the time is
the median of 5 runs, since t(50) is a tenth of a second). A second table holds N_a
and varies N_t (CBBA): memory against the tasks. Usage:
python benchmarks/bench_growth.py [--agents 25 50 100 200 400 1000] [--protocols cbba ...]
    [--digest-up-to 1000] [--repeats 5] [--tasks-at 100 --tasks 100 200 400 800 1600]
The default takes about 7 minutes on 2 cores (N_a = 1000: 1.3-1.6 min for CBBA, 1.2 min
for ED-CBBA, 2-2.5 min for ed-cbba-digest).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

SCENARIO = """
name: growth
seed: 1
world:
  area_m: [{side}, {side}]
  agents: {{count: {agents}, placement: chained, link_range_m: 10}}
  tasks: {{count: {tasks}}}
algorithm: {{protocol: {protocol}, bundle_size: 5, termination: quiet, max_rounds: 100000}}
channel: {{range_m: 10, loss: {{model: none}}}}
"""

CHILD = """
import json, resource, sys, time
from edcbba.run import RunSpec, run_one
from edcbba.scenario import parse_scenario
spec = RunSpec(parse_scenario(sys.argv[1]), 0)
# A small run first: imports, compiled loops and caches are the process's, not the run's.
run_one(RunSpec(parse_scenario(sys.argv[2]), 0))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
walls = []
for _ in range(int(sys.argv[3])):  # the same run again: the median of its times
    started = time.perf_counter()
    row = run_one(spec).run
    walls.append(time.perf_counter() - started)
    if len(walls) == 1:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
wall = sorted(walls)[len(walls) // 2]
print(json.dumps({"rounds": int(row["rounds"]), "wall_s": wall, "peak_mib": peak,
                  "run_mib": peak - before, "converged": bool(row["converged"])}))
"""


def measure(agents: int, protocol: str, tasks: int | None = None, repeats: int = 1) -> dict:
    """A run in a fresh interpreter: its rounds, wall time (median of `repeats`), memory."""
    tasks = 2 * agents if tasks is None else tasks
    text = SCENARIO.format(side=2 * agents, agents=agents, tasks=tasks, protocol=protocol)
    small = SCENARIO.format(side=2 * agents, agents=8, tasks=16, protocol=protocol)
    out = subprocess.run([sys.executable, "-c", CHILD, text, small, str(repeats)],
                         capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[25, 50, 100, 200, 400, 1000])
    parser.add_argument("--protocols", nargs="+", default=["cbba", "ed-cbba", "ed-cbba-digest"])
    parser.add_argument("--digest-up-to", type=int, default=1000,
                        help="largest N_a for ed-cbba-digest (N_a = 1000 takes about 2.5 min)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="runs timed (the median) up to N_a = 200; one above")  # fmt: skip
    parser.add_argument("--tasks-at", type=int, default=100, help="N_a of the tasks table")
    parser.add_argument("--tasks", type=int, nargs="*", default=[100, 200, 400, 800, 1600],
                        help="N_t of the tasks table (none: no table)")  # fmt: skip
    args = parser.parse_args()
    print("N_t = 2 N_a, K = 5, chained 10 m, square of side 2 N_a m, ideal channel, quiet rule")
    header = (f"{'rounds':>6} {'s/run':>8} {'ms/round':>9} {'peak MiB':>9} {'run MiB':>8}")
    print(f"{'protocol':14} {'N_a':>5} {header} {'t/t(first)':>10}")
    ratios = []
    for protocol in args.protocols:
        first = None
        walls = {}
        for agents in args.agents:
            if protocol == "ed-cbba-digest" and agents > args.digest_up_to:
                print(f"{protocol:14} {agents:5d} (skipped: above --digest-up-to)", flush=True)
                continue
            m = measure(agents, protocol, repeats=args.repeats if agents <= 200 else 1)
            walls[agents] = m["wall_s"]
            first = first or m["wall_s"]
            print(f"{protocol:14} {agents:5d} {_row(m)} {m['wall_s'] / first:10.1f}", flush=True)
        if 50 in walls and 200 in walls:
            ratios.append(f"{protocol} {walls[200] / walls[50]:.1f}")
    if ratios:
        print("t(200)/t(50): " + ", ".join(ratios))
    if args.tasks:
        print(f"\ncbba, N_a = {args.tasks_at}, N_t varied (same layout)")
        print(f"{'N_t':>5} {header}")
        for tasks in args.tasks:
            print(f"{tasks:5d} {_row(measure(args.tasks_at, 'cbba', tasks))}", flush=True)


def _row(m: dict) -> str:
    per_round = 1000 * m["wall_s"] / m["rounds"]
    return (f"{m['rounds']:6d} {m['wall_s']:8.2f} {per_round:9.2f} {m['peak_mib']:9.0f} "
            f"{m['run_mib']:8.1f}")  # fmt: skip

if __name__ == "__main__":
    main()

"""How a run's cost grows with the team: N_a = 25 ... 1000 agents, N_t = 2 N_a tasks.

CBBA, ED-CBBA and the loss-robust ed-cbba-digest to the quiet rule, sync rounds, ideal
channel, agents chained 10 m apart in a square of side 2 N_a m, K = 5. Prints rounds,
seconds per run, milliseconds per round and the peak resident memory of the process
that ran it (each run in a fresh process, so that the peak is that run's). Usage:
python benchmarks/bench_growth.py [--agents 25 50 100 200] [--protocols cbba ...]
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
started = time.perf_counter()
row = run_one(spec).run
wall = time.perf_counter() - started
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"rounds": int(row["rounds"]), "wall_s": wall, "peak_mib": peak,
                  "converged": bool(row["converged"])}))
"""


def measure(agents: int, protocol: str) -> dict:
    """One run in a fresh interpreter: its rounds, wall time and peak memory."""
    text = SCENARIO.format(side=2 * agents, agents=agents, tasks=2 * agents, protocol=protocol)
    out = subprocess.run([sys.executable, "-c", CHILD, text], capture_output=True, text=True,
                         check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[25, 50, 100, 200])
    parser.add_argument("--protocols", nargs="+", default=["cbba", "ed-cbba", "ed-cbba-digest"])
    args = parser.parse_args()
    print("N_t = 2 N_a, K = 5, chained 10 m, square of side 2 N_a m, ideal channel, quiet rule")
    print(f"{'protocol':14} {'N_a':>5} {'rounds':>6} {'s/run':>8} {'ms/round':>9} "
          f"{'peak MiB':>9} {'t/t(first)':>10}")  # fmt: skip
    for protocol in args.protocols:
        first = None
        for agents in args.agents:
            m = measure(agents, protocol)
            first = first or m["wall_s"]
            per_round = 1000 * m["wall_s"] / m["rounds"]
            print(f"{protocol:14} {agents:5d} {m['rounds']:6d} {m['wall_s']:8.2f} "
                  f"{per_round:9.2f} {m['peak_mib']:9.0f} {m['wall_s'] / first:10.1f}",
                  flush=True)  # fmt: skip

if __name__ == "__main__":
    main()

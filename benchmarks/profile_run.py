"""Profile one run and print the functions that take the time (cProfile, by own time).

Default: the paper's layout at its largest, 50 agents and 250 tasks, K = 5, chained
10 m, ideal channel, sync rounds, CBBA to the quiet rule. Usage:
python benchmarks/profile_run.py [--agents N] [--tasks M] [--protocol P] [--top K]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

from edcbba.run import RunSpec, run_one
from edcbba.scenario import parse_scenario

SCENARIO = """
name: profile
seed: 1
world:
  area_m: [{side}, {side}]
  agents: {{count: {agents}, placement: chained, link_range_m: 10}}
  tasks: {{count: {tasks}}}
algorithm: {{protocol: {protocol}, bundle_size: 5, termination: quiet, max_rounds: 10000}}
channel: {{range_m: 10, loss: {{model: none}}}}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--agents", type=int, default=50)
    parser.add_argument("--tasks", type=int, default=250)
    parser.add_argument("--protocol", default="cbba")
    parser.add_argument("--top", type=int, default=15)
    args = parser.parse_args()
    # The paper's 100 m square, or the growth layout's 2 N_a m for larger teams.
    side = max(100, 2 * args.agents)
    text = SCENARIO.format(side=side, agents=args.agents, tasks=args.tasks, protocol=args.protocol)
    spec = RunSpec(parse_scenario(text), 0)
    run_one(spec)  # warm up imports and caches
    profiler = cProfile.Profile()
    started = time.perf_counter()
    profiler.enable()
    row = run_one(spec).run
    profiler.disable()
    wall = time.perf_counter() - started
    print(f"{args.protocol}, {args.agents} agents, {args.tasks} tasks: {row['rounds']} rounds, "
          f"{wall:.2f} s under the profiler ({1000 * wall / row['rounds']:.1f} ms/round)")
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(args.top)
    print(out.getvalue())


if __name__ == "__main__":
    main()

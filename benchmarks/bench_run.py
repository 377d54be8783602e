"""Time one run of the paper's largest layout: 50 agents, 100 tasks, K = 5, chained, ideal channel.

Prints milliseconds per round and per run, for CBBA, ED-CBBA and the loss-robust
ed-cbba-digest (pruning, digests, the tie-break), and peak memory of a
run (tracemalloc). Usage: python benchmarks/bench_run.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc

from edcbba.run import RunSpec, run_one
from edcbba.scenario import parse_scenario

SCENARIO = """
name: bench
seed: 1
world:
  area_m: [100, 100]
  agents: {{count: 50, placement: chained, link_range_m: 10}}
  tasks: {{count: 100}}
algorithm: {{protocol: {protocol}, bundle_size: 5, termination: {termination}}}
channel: {{range_m: 10, loss: {{model: none}}}}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    run_one(RunSpec(parse_scenario(SCENARIO.format(protocol="cbba", termination="oracle")), 0))
    print("50 agents, 100 tasks, K = 5, chained 10 m, ideal channel, sync rounds")
    print(
        f"{'protocol':14} {'termination':11} {'rounds':>6} {'ms/round':>9} {'ms/run':>8} "
        f"{'peak MiB':>9}"
    )
    for termination in ("oracle", "quiet"):
        for protocol in ("cbba", "ed-cbba", "ed-cbba-digest"):
            spec_base = parse_scenario(SCENARIO.format(protocol=protocol, termination=termination))
            times, rounds = [], []
            for r in range(args.repeats):
                spec = RunSpec(spec_base, r)
                started = time.perf_counter()
                row = run_one(spec).run
                times.append(time.perf_counter() - started)
                rounds.append(row["rounds"])
            tracemalloc.start()
            run_one(RunSpec(spec_base, 0))
            peak = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            per_round = statistics.mean(t / n for t, n in zip(times, rounds, strict=True))
            print(
                f"{protocol:14} {termination:11} {statistics.mean(rounds):6.1f} "
                f"{1000 * per_round:9.2f} {1000 * statistics.mean(times):8.1f} {peak:9.1f}"
            )


if __name__ == "__main__":
    main()

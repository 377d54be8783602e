"""Wall time of the agents' runs over each channel backend: netsim against ns-3.

Runs the first ``--runs`` worlds of ``scenarios/channel-ns3-wifi.yaml`` (CBBA, sync
rounds, 10 agents on 802.11a) on ``--backend`` in this process and prints the runs per
second and the seconds per run. Pair the two with farm-bench:

    farm-bench -n 5 -- .venv/bin/python benchmarks/bench_ns3.py --backend ns3 \\
        --vs '.venv/bin/python benchmarks/bench_ns3.py --backend netsim'
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from edcbba.experiment import expand
from edcbba.run import run_one
from edcbba.scenario import load_scenario

SCENARIO = Path(__file__).parents[1] / "scenarios" / "channel-ns3-wifi.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("netsim", "ns3"), default="ns3")
    parser.add_argument("--protocol", default="cbba")
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args()
    scenario, _ = load_scenario(SCENARIO)
    specs = [
        s for s in expand(scenario)
        if dict(s.swept)["channel.backend"] == args.backend
        and dict(s.swept)["algorithm.protocol"] == args.protocol
    ][: args.runs]  # fmt: skip
    started = time.perf_counter()
    for spec in specs:
        row = run_one(spec).run
        assert row["error"] is None, row["error"]
    elapsed = time.perf_counter() - started
    print(f"{args.backend} {args.protocol}: {len(specs)} runs in {elapsed:.2f} s, "
          f"{elapsed / len(specs):.3f} s per run")  # fmt: skip


if __name__ == "__main__":
    main()

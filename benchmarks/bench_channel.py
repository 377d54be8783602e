"""Channel speed: delivered packets per wall-clock second, collisions and CSMA on.

Layouts: "in range" puts every node within 5 m (one collision domain); "realistic"
spreads nodes uniformly over a square sized for a mean degree of about 10 at the
Wi-Fi preset's 51.5 m range (hidden terminals, spatial reuse). Traffic: each node
sends Poisson 100-byte messages at 20 per second ("poisson") or is saturated (sends
again as soon as its radio is idle). Channel: the wifi-6mbps preset (802.11 DCF,
SINR reception, log-distance) and the same with unit-disk reception.
With --trace every frame's outcome at every node is kept (`netsim.trace.FrameTrace`).
Every radio's arrivals are taken every --read-every-s simulated seconds (0.1), as
agents read their inboxes: an inbox never read keeps every delivery alive, and the
garbage collector's passes over them grow with the run. A short run of each reception
model first loads the compiled loops, so that no row pays for it.
With --csv the rows are also written to a CSV file; with --plot, a bar chart of the
delivered packets a second of each row, against the 100 000 mark and, with
--baseline CSV, against an earlier run's rows.
With --repeats K each row runs K times and the run of median wall time is shown.
Usage: python benchmarks/bench_channel.py [--sim-s SECONDS] [--read-every-s S] [--trace]
       [--repeats K] [--csv OUT.csv] [--plot OUT.png [--baseline EARLIER.csv]]
"""

from __future__ import annotations

import argparse
import csv
import gc
import math
import time
from pathlib import Path

import numpy as np
import simpy

from netsim import Medium, channel_config_from_mapping
from netsim.trace import FrameTrace


def run(n, layout, traffic, reception, sim_s, seed=1, trace=False, read_every_s=0.1):
    mapping = {"preset": "wifi-6mbps"}
    if reception != "sinr":
        mapping["reception"] = reception
    config = channel_config_from_mapping(mapping)
    rng = np.random.default_rng(seed)
    side = 5.0 if layout == "in range" else 51.46 * math.sqrt(math.pi * n / 10.0)
    positions = rng.uniform(0.0, side, (n, 2))
    env = simpy.Environment()
    observer = FrameTrace(n) if trace else None
    medium = Medium(env, config, positions, np.random.default_rng(seed), observer=observer)
    traffic_rng = np.random.default_rng(seed + 1)

    def saturated(node):
        radio = medium.radio(node)
        while True:
            radio.send(node, 100)
            yield radio.when_idle()

    def poisson():
        while True:
            yield env.timeout(traffic_rng.exponential(1.0 / (20.0 * n)))
            medium.radio(int(traffic_rng.integers(n))).send(None, 100)

    def reader():
        radios = [medium.radio(node) for node in range(n)]
        while True:
            yield env.timeout(read_every_s)
            for radio in radios:
                radio.take_arrived()

    if traffic == "saturated":
        for node in range(n):
            env.process(saturated(node))
    else:
        env.process(poisson())
    if read_every_s > 0.0:
        env.process(reader())
    gc.collect()  # the rows before leave cycles; none of their collection is timed here
    started = time.perf_counter()
    env.run(until=sim_s)
    wall = time.perf_counter() - started
    c = medium.counts()
    return c["receptions"] / wall, c["frames"] / wall, c, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--sim-s", type=float, default=1.0, help="simulated s (saturated; Poisson 4 times)"
    )
    parser.add_argument(
        "--read-every-s", type=float, default=0.1, help="take the arrivals this often (0: never)"
    )
    parser.add_argument("--trace", action="store_true", help="keep a frame trace")
    parser.add_argument(
        "--repeats", type=int, default=1, help="runs of each row; the median is shown"
    )
    parser.add_argument("--csv", help="write the rows to this CSV file")
    parser.add_argument("--plot", help="draw the delivered packets a second to this PNG")
    parser.add_argument("--baseline", help="an earlier --csv to draw beside this run")
    args = parser.parse_args()
    if args.baseline and not args.plot:
        parser.error("--baseline is read only with --plot")
    for reception in ("sinr", "unit_disk"):
        run(20, "in range", "saturated", reception, 0.01, trace=args.trace)
    print(f"{'nodes':>5} {'layout':10} {'traffic':10} {'rx':9} {'deliv/s':>9} "
          f"{'frames/s':>9} {'busy':>5} {'wall s':>7}")
    rows = []
    for n in (50, 200):
        for layout in ("in range", "realistic"):
            for traffic in ("poisson", "saturated"):
                for reception in ("sinr", "unit_disk"):
                    sim_s = args.sim_s if traffic == "saturated" else 4 * args.sim_s
                    runs = sorted(
                        (run(n, layout, traffic, reception, sim_s, trace=args.trace,
                             read_every_s=args.read_every_s)
                         for _ in range(max(1, args.repeats))),
                        key=lambda r: r[3],
                    )  # fmt: skip
                    dps, fps, c, wall = runs[len(runs) // 2]  # the median wall time
                    print(f"{n:5d} {layout:10} {traffic:10} {reception:9} {dps:9.0f} "
                          f"{fps:9.0f} {c['busy_fraction']:5.2f} {wall:7.2f}")
                    rows.append({
                        "nodes": n, "layout": layout, "traffic": traffic,
                        "reception": reception, "delivered_per_s": round(dps),
                        "frames_per_s": round(fps), "busy": round(c["busy_fraction"], 3),
                        "wall_s": round(wall, 3),
                    })  # fmt: skip
    if args.csv:
        with open(args.csv, "w", newline="") as out:
            writer = csv.DictWriter(out, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    if args.plot:
        baseline = None
        if args.baseline:
            with open(args.baseline, newline="") as earlier:
                baseline = [float(r["delivered_per_s"]) for r in csv.DictReader(earlier)]
            if len(baseline) != len(rows):
                parser.error(f"--baseline {args.baseline!r} has {len(baseline)} rows, "
                             f"this run {len(rows)}")  # fmt: skip
        plot(rows, baseline, args.plot, Path(args.baseline).stem if args.baseline else "")


def plot(rows, baseline, path, baseline_label):
    """Delivered packets a second per row, log scale, beside `baseline`'s if given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{r['nodes']} {r['layout'].replace('realistic', 'spread')}\n"
              f"{r['traffic']} {r['reception'].replace('_', ' ')}" for r in rows]  # fmt: skip
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(12, 4.5))
    width = 0.4 if baseline is not None else 0.7
    if baseline is not None:
        ax.bar(x - width / 2, baseline, width, label=baseline_label, color="0.7")
    ax.bar(x + (width / 2 if baseline is not None else 0.0),
           [r["delivered_per_s"] for r in rows], width, label="this run")  # fmt: skip
    ax.axhline(1e5, color="C3", linestyle="--", linewidth=1, label="100 000 a second")
    ax.set_yscale("log")
    ax.set_ylabel("delivered packets per wall-clock second")
    ax.set_xticks(x, labels, fontsize=7, rotation=90)
    ax.legend(fontsize=8)
    ax.set_title("bench_channel.py: the medium alone, collisions and CSMA on")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()

"""Delivery ratio against offered load for the MACs `none`, `jitter` and `csma`.

A validation study of the medium alone (no task allocation): n nodes all in range,
INET unit-disk reception with half-duplex radios, each node offering Poisson traffic of
fixed-size frames; the offered load G is the total frame time per unit time. Prints the
table and writes ``docs/channel/delivery_vs_load.png``. Pure ALOHA's S = G e^{-2G} is
drawn for reference (its delivery ratio S / G = e^{-2G}).

Usage: python -m studies.channel_load [--nodes 20] [--seconds 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import simpy  # noqa: E402

from netsim import Medium, channel_config_from_mapping  # noqa: E402

FRAME_BYTES = 100


def delivery_ratio(mac: str, load: float, nodes: int, seconds: float, seed: int) -> float:
    """Receptions / (frames sent x (n - 1)) at offered load ``load``."""
    config = channel_config_from_mapping(
        {
            "range_m": 50,
            "bitrate_bps": 250_000,
            "reception": "unit_disk",
            "mac": {"kind": mac, "jitter_s": 0.01},
        }
    )
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0, 20, size=(nodes, 2))
    env = simpy.Environment()
    medium = Medium(env, config, positions, rng)
    frame_s = medium.airtime_s(FRAME_BYTES)
    rate = load / (nodes * frame_s)
    traffic = np.random.default_rng(seed + 1)

    def source(node: int):
        radio = medium.radio(node)
        while True:
            yield env.timeout(traffic.exponential(1.0 / rate))
            radio.send(node, FRAME_BYTES)

    for node in range(nodes):
        env.process(source(node))
    env.run(until=seconds)
    counts = medium.counts()
    sent = counts["transmissions"]
    return counts["receptions"] / max(1, sent * (nodes - 1))


def main() -> None:
    """Measure, print and plot."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--nodes", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--out", type=Path, default=Path("docs/channel/delivery_vs_load.png"))
    args = parser.parse_args()
    loads = [0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]
    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    print(f"{'G':>5} " + " ".join(f"{m:>8}" for m in ("none", "jitter", "csma")) + "  e^-2G")
    curves = {}
    for mac in ("none", "jitter", "csma"):
        curves[mac] = [delivery_ratio(mac, g, args.nodes, args.seconds, 7) for g in loads]
        ax.plot(loads, curves[mac], "o-", label=f"MAC {mac}")
    for n, g in enumerate(loads):
        print(f"{g:5.2f} " + " ".join(f"{curves[m][n]:8.3f}" for m in curves)
              + f"  {np.exp(-2 * g):.3f}")  # fmt: skip
    grid = np.linspace(0.05, 2.0, 100)
    ax.plot(grid, np.exp(-2 * grid), "k--", lw=1, label="pure ALOHA theory $e^{-2G}$")
    ax.set_xlabel("offered load G (frame times per frame time, all nodes)")
    ax.set_ylabel("delivery ratio per receiver")
    ax.set_title(f"{args.nodes} nodes in range, unit disk, half-duplex, Poisson, 100 B at 250 kbps")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""The DCF's backoff timers: one SimPy event for the earliest, the order of one per timer.

`netsim.mac.Dcf` keeps the timers of the nodes that resume after a frame itself and
queues only the earliest in SimPy. ``Dcf.reference`` queues every timer when it is
set, as one SimPy timeout per timer did; every frame's outcome at every node must be
the same either way.
"""

import math

import numpy as np
import pytest
import simpy

from netsim import Medium, channel_config_from_mapping
from netsim.mac import Dcf
from netsim.trace import FrameTrace

WIFI = {"preset": "wifi-6mbps"}


def _trace(mapping, n, spread, traffic, sim_s, seed):
    """Every frame's row of a run, and the medium's counters."""
    config = channel_config_from_mapping(mapping)
    rng = np.random.default_rng(seed)
    side = config.range_m * math.sqrt(math.pi * n / 10.0) if spread else 5.0
    env = simpy.Environment()
    trace = FrameTrace(n)
    medium = Medium(
        env, config, rng.uniform(0.0, side, (n, 2)), np.random.default_rng(seed), observer=trace
    )
    traffic_rng = np.random.default_rng(seed + 1)

    def saturated(node):
        radio = medium.radio(node)
        while True:
            radio.send(node, 100)
            yield radio.when_idle()

    def rounds():  # every node at the same instant, as the agents' sync rounds send
        while True:
            for node in range(n):
                medium.radio(node).send(node, 100)
            yield env.timeout(0.01)

    def poisson():
        while True:
            yield env.timeout(traffic_rng.exponential(1.0 / (50.0 * n)))
            medium.radio(int(traffic_rng.integers(n))).send(None, 100)

    if traffic == "saturated":
        for node in range(n):
            env.process(saturated(node))
    else:
        env.process(rounds() if traffic == "rounds" else poisson())
    env.run(until=sim_s)
    return trace.records(), medium.counts()


CASES = [
    (WIFI, 30, False, "saturated"),
    (WIFI, 60, True, "saturated"),
    ({**WIFI, "reception": "unit_disk"}, 40, False, "rounds"),
    ({**WIFI, "reception": "unit_disk"}, 60, True, "poisson"),
    ({**WIFI, "mac": {"post_backoff": True}}, 30, False, "rounds"),
    ({**WIFI, "mac": {"post_backoff": True, "sense_delay_s": 4e-6}}, 40, True, "saturated"),
    ({**WIFI, "mac": {"access_jitter_s": 2e-4}}, 30, False, "rounds"),
    ({**WIFI, "queue": "fifo", "max_frame_bytes": 60}, 30, False, "rounds"),
]


@pytest.mark.parametrize(("mapping", "n", "spread", "traffic"), CASES)
def test_queued_timers_give_every_frame_the_outcome_of_one_timeout_per_timer(
    monkeypatch, mapping, n, spread, traffic
):
    queued, counts = _trace(mapping, n, spread, traffic, 0.03, seed=n)
    monkeypatch.setattr(Dcf, "reference", True)
    reference, reference_counts = _trace(mapping, n, spread, traffic, 0.03, seed=n)
    assert counts == reference_counts
    assert counts["frames"] > 20
    assert counts["drops_collision"] > 0  # contention, not frames one by one
    for column, values in reference.items():
        np.testing.assert_array_equal(queued[column], values, err_msg=column)

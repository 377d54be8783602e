"""Small fixtures for the netsim tests."""

import math

import numpy as np
import pytest
import simpy

from netsim import ChannelConfig, LossConfig, Medium, channel_config_from_mapping
from netsim.trace import FrameTrace


def build_medium(positions_m, *, seed=0, loss=None, **channel):
    """Return (env, medium) for the given positions and channel settings."""
    env = simpy.Environment()
    config = ChannelConfig(loss=loss or LossConfig(), **channel)
    medium = Medium(env, config, np.asarray(positions_m, dtype=float), np.random.default_rng(seed))
    return env, medium


def build_medium_from_mapping(mapping, positions, seed=0):
    """Return (env, medium) for a scenario-style channel mapping."""
    env = simpy.Environment()
    medium = Medium(
        env, channel_config_from_mapping(mapping), np.asarray(positions, float),
        np.random.default_rng(seed),
    )
    return env, medium


@pytest.fixture
def make_medium():
    return build_medium


@pytest.fixture
def medium_for():
    return build_medium_from_mapping


@pytest.fixture
def cluster_positions():
    """Ten nodes inside a 1 m square: everyone hears everyone at range 10 m."""
    return np.random.default_rng(123).uniform(0.0, 1.0, size=(10, 2))


def frame_trace(mapping, n, spread, traffic, sim_s, seed, medium_out=None, mobility=None):
    """Every frame's row of a run, and the medium's counters.

    `n` nodes within 5 m, or (`spread`) at a mean degree of about 10; `traffic`
    ``saturated`` (each node sends again once idle), ``rounds`` (every node at once,
    every 10 ms) or ``poisson`` (50 messages a second per node). The medium is
    appended to `medium_out` if given; `mobility`, if given, makes the nodes' mobility
    model from their start positions.
    """
    config = channel_config_from_mapping(mapping)
    rng = np.random.default_rng(seed)
    side = config.range_m * math.sqrt(math.pi * n / 10.0) if spread else 5.0
    env = simpy.Environment()
    trace = FrameTrace(n)
    positions = rng.uniform(0.0, side, (n, 2))
    medium = Medium(
        env, config, positions, np.random.default_rng(seed), observer=trace,
        mobility=None if mobility is None else mobility(positions),
    )  # fmt: skip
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
    if medium_out is not None:
        medium_out.append(medium)
    env.run(until=sim_s)
    return trace.records(), medium.counts()

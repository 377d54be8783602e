"""Small fixtures for the netsim tests."""

import numpy as np
import pytest
import simpy

from netsim import ChannelConfig, LossConfig, Medium, channel_config_from_mapping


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

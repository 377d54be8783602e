"""The frame trace: every frame at every receiver, consistent with the counters."""

import numpy as np
import pytest
import simpy

from netsim import Medium, channel_config_from_mapping
from netsim.trace import OUTCOMES, UNFINISHED, FrameTrace, NoTrace

#: Levels and settings the relation is checked at (poisson traffic, crowded enough to
#: collide, lossy, fragmented where it says so).
LEVELS = {
    "default": {"range_m": 30.0, "loss": {"model": "bernoulli", "p": 0.2}},
    "unit_disk": {
        "preset": "wifi-6mbps",
        "reception": "unit_disk",
        "loss": {
            "model": "gilbert_elliott",
            "p_good_to_bad": 0.1,
            "p_bad_to_good": 0.3,
            "loss_bad": 0.8,
        },
    },
    "sinr": {"preset": "wifi-6mbps"},
    "sinr_fading": {"preset": "wifi-6mbps", "phy": {"fading": "rayleigh"}},
    "sinr_fragments": {"preset": "wifi-6mbps", "max_frame_bytes": 400},
    "csma_802154": {"preset": "802.15.4", "max_frame_bytes": 60},
}


def _traffic(level, until_s, seed=3, n=12, trace=None):
    """Poisson sends of random sizes for ``until_s``; returns (medium, its trace)."""
    config = channel_config_from_mapping(LEVELS[level])
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0.0, 60.0, (n, 2))
    env = simpy.Environment()
    trace = FrameTrace(n) if trace is None else trace
    medium = Medium(env, config, positions, np.random.default_rng(seed), observer=trace)
    traffic = np.random.default_rng(seed + 1)

    def source():
        while True:
            yield env.timeout(traffic.exponential(2e-3 if level != "csma_802154" else 2e-2))
            node = int(traffic.integers(n))
            medium.radio(node).send(("payload", node), int(traffic.integers(20, 1000)))

    env.process(source())
    env.run(until=until_s)
    return medium, trace


def _message_outcomes(records):
    """Per (message, receiver): unfinished if any frame is, else the first drop, else OK."""
    keys = records["message"] * 10_000 + records["receiver"]
    outcome = records["outcome"]
    result = {}
    for key, code in zip(keys.tolist(), outcome.tolist(), strict=True):
        previous = result.get(key, 0)
        if previous == UNFINISHED or code == UNFINISHED:
            result[key] = UNFINISHED
        elif previous == 0:
            result[key] = code
    return np.bincount(list(result.values()), minlength=len(OUTCOMES))


def _check(medium, trace):
    counts = medium.counts()
    records = trace.records()
    assert np.unique(records["frame"]).size == len(trace) == counts["frames"]
    assert np.unique(records["message"]).size == counts["transmissions"]
    assert (
        records["bytes"][np.unique(records["frame"], return_index=True)[1]].sum()
        == (counts["bytes_sent"])
    )
    assert not np.any(records["sender"] == records["receiver"])
    per_message = _message_outcomes(records)
    assert per_message[0] == counts["receptions"]
    for code, name in enumerate(OUTCOMES[1:-1], start=1):
        assert per_message[code] == counts[f"drops_{name}"], name
    if counts["frames"] == counts["transmissions"]:
        rows = np.bincount(records["outcome"], minlength=len(OUTCOMES))
        assert np.array_equal(rows, per_message)
    return counts, records


@pytest.mark.parametrize("level", sorted(LEVELS))
@pytest.mark.parametrize("until_s", [0.2, 0.2371])
def test_rows_count_to_the_counters(level, until_s):
    """Stopped at any instant, frames in flight included, the rows match the counters."""
    until = until_s * (10 if level == "csma_802154" else 1)
    medium, trace = _traffic(level, until)
    counts, records = _check(medium, trace)
    assert counts["frames"] > 50
    reasons = {OUTCOMES[c] for c in np.unique(records["outcome"])}
    assert "delivered" in reasons and len(reasons) >= 3


def test_fragments_differ_from_messages():
    """With fragments, a receiver that misses one fragment has delivered rows but no reception."""
    medium, trace = _traffic("sinr_fragments", 0.3)
    counts, records = _check(medium, trace)
    assert counts["frames"] > counts["transmissions"]
    assert np.count_nonzero(records["outcome"] == 0) > counts["receptions"]


@pytest.mark.parametrize("level", sorted(LEVELS))
def test_tracing_changes_nothing(level):
    """A traced medium counts exactly what an untraced one does."""
    traced, _ = _traffic(level, 0.15)
    plain, _ = _traffic(level, 0.15, trace=NoTrace())
    assert traced.counts() == plain.counts()


def test_describe_sees_every_frame():
    """The describe callback sees each frame's payload once, at its start."""
    trace = FrameTrace(12, describe=lambda payload: payload[1])
    medium, _ = _traffic("sinr_fragments", 0.1, trace=trace)
    info = trace.info()
    assert len(info) == medium.counts()["frames"]
    records = trace.records()
    assert np.array_equal(np.asarray(info)[records["frame"]], records["sender"])
    assert np.all(records["t_end_s"] > records["t_start_s"])


def test_default_observer_does_nothing():
    env = simpy.Environment()
    medium = Medium(
        env, channel_config_from_mapping({}), np.zeros((3, 2)), np.random.default_rng(0)
    )
    assert isinstance(medium.observer, NoTrace)

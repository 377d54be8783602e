"""ns-3's LR-WPAN as a channel backend: its rules, its frames, its receiver, its counters.

The preset ``802.15.4-ns3`` is IEEE 802.15.4 as ns-3 3.37 has it; netsim runs the same
physics from it. The tests that run ns-3 skip, with the reason, where ns-3 3.37 or a
compiler is absent (``apt-get install libns3-dev libns3.37 g++``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import simpy

from netsim import ChannelConfigError, Medium, channel_config_from_mapping
from netsim.error_rate import MODES, chunk_success
from netsim.ns3 import Ns3Medium
from tests.ns3_available import needs_ns3

WPAN = {"preset": "802.15.4-ns3", "backend": "ns3"}


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ({"phy": {"noise_figure_db": 10.0}}, "channel.phy.noise_figure_db = 10.0"),
        ({"phy": {"sensitivity_dbm": -95.0}}, "channel.phy.sensitivity_dbm = -95.0"),
        ({"phy": {"cca_threshold_dbm": -77.0}}, "channel.phy.cca_threshold_dbm = -77.0"),
        ({"phy": {"chunks": "every_change"}}, "channel.phy.chunks = 'every_change'"),
        ({"phy": {"arrival_order": "sender"}}, "channel.phy.arrival_order = 'sender'"),
        ({"mac": {"cca_samples": "window"}}, "channel.mac.cca_samples = 'window'"),
        ({"mac": {"turnaround_s": 0.0}}, "channel.mac.turnaround_s = 0.0"),
        ({"mac": {"rx_turnaround_s": 0.0}}, "channel.mac.rx_turnaround_s = 0.0"),
        ({"mac": {"max_be": 9}}, "channel.mac.max_be = 9"),
        ({"mac": {"max_backoffs": 6}}, "channel.mac.max_backoffs = 6"),
        ({"max_frame_bytes": 100}, "channel.max_frame_bytes = 100"),
        ({"header_bytes": 13}, "channel.header_bytes = 13"),
    ],
)
def test_a_setting_lrwpan_in_ns3_cannot_express_is_refused_naming_the_key(extra, key):
    mapping = {**WPAN, **extra}
    for section in ("mac", "phy"):
        if section in extra:
            mapping[section] = dict(extra[section])
    with pytest.raises(ChannelConfigError, match=f"{key}.*the ns-3 backend cannot express it"):
        channel_config_from_mapping(mapping)


def test_the_cc2420_preset_is_refused_on_ns3_and_names_the_preset_to_start_from():
    with pytest.raises(
        ChannelConfigError, match="cannot express it.*start from preset 802.15.4-ns3"
    ):
        channel_config_from_mapping({"preset": "802.15.4", "backend": "ns3"})


def test_the_ns3_receiver_in_netsim_terms():
    phy = channel_config_from_mapping(WPAN).phy
    # kT over LrWpanPhy's five 1 MHz bins, no noise figure (k = 1.3803e-23, T = 290 K).
    assert phy.noise_dbm() == pytest.approx(10 * math.log10(1.3803e-23 * 290 * 5e6 * 1e3))
    assert phy.noise_dbm() == pytest.approx(-106.987, abs=1e-3)
    # No sensitivity: the lock rule (SINR > -5 dB) binds first on a quiet channel.
    assert phy.sensitivity_dbm < phy.noise_dbm() + phy.lock_sinr_db


def _medium(backend, positions, mapping=None, seed=1):
    env = simpy.Environment()
    config = channel_config_from_mapping({**WPAN, **(mapping or {}), "backend": backend})
    cls = Ns3Medium if backend == "ns3" else Medium
    return env, cls(env, config, np.asarray(positions, float), np.random.default_rng(seed))


def _counts(backend, positions, traffic, until, mapping=None, seed=1):
    env, medium = _medium(backend, positions, mapping, seed)
    got = []

    def listen(radio):
        while True:
            yield radio.arrival()
            got.extend(radio.take_arrived())

    for i in range(len(positions)):
        env.process(listen(medium.radio(i)))
    env.process(traffic(env, medium))
    env.run(until=until)
    counts = medium.counts()
    if backend == "ns3":
        medium.close()
    return counts, got


@needs_ns3
def test_a_long_message_goes_as_frames_and_arrives_after_the_last_one():
    def one(env, medium):
        medium.radio(0).send("long", 300)
        yield env.timeout(0)

    counts, got = _counts("ns3", [[0, 0], [20, 0], [400, 0]], one, until=0.1)
    # 300 bytes at 116 per frame: 116 + 116 + 68, each with 11 bytes of MAC header and FCS.
    assert counts["frames"] == 3 and counts["transmissions"] == 1
    assert counts["bytes_sent"] == 127 + 127 + 79
    airtime = sum(192e-6 + 8 * b / 250e3 for b in (127, 127, 79))
    assert counts["airtime_s"] == pytest.approx(airtime, abs=1e-9)
    (delivery,) = got
    assert delivery.receiver == 1 and delivery.payload == "long" and delivery.size_bytes == 300
    # After three accesses (backoff, CCA, turnaround) the last frame's end and 20 m of flight.
    last = 192e-6 + 8 * 79 / 250e3
    assert delivery.arrival_s > delivery.sent_s + airtime
    assert delivery.arrival_s - last - 20 / 299792458 > 2 * (128e-6 + 192e-6)
    # The node 400 m away (-118 dBm, SINR -11 dB) cannot lock on: out of range.
    assert counts["receptions"] == 1 and counts["drops_range"] == 1


@needs_ns3
@pytest.mark.parametrize("distance_m", [165.0, 175.0])
def test_one_link_loses_frames_as_the_oqpsk_error_model_says_on_both_backends(distance_m):
    n = 400

    def stream(env, medium):
        for k in range(n):
            medium.radio(0).send(k, 100)
            yield env.timeout(0.01)

    phy = channel_config_from_mapping(WPAN).phy
    snr_db = phy.tx_power_dbm - 40.05 - 30 * math.log10(distance_m) - phy.noise_dbm()
    theory = float(chunk_success("oqpsk", MODES["oqpsk-250kbps"],
                                 np.array([10 ** (snr_db / 10)]), (6 + 111) * 8)[0])  # fmt: skip
    assert 0.5 < theory < 0.97  # on the cliff
    tolerance = 4 * math.sqrt(theory * (1 - theory) / n)
    for backend in ("ns3", "netsim"):
        counts, _ = _counts(backend, [[0, 0], [distance_m, 0]], stream, until=n * 0.01 + 0.1)
        assert abs(counts["receptions"] / n - theory) <= tolerance, (backend, counts, theory)
        assert counts["receptions"] + counts["drops_sinr"] == n


@needs_ns3
def test_synchronised_rounds_in_a_cluster_agree_between_the_backends():
    """Ten nodes within 5 m each send a 50-byte frame at every round's start.

    Frames, channel-access give-ups and receptions agree over 24 worlds (paired);
    the per-world means come from a run of 48 worlds in the cross-check's reading.
    """
    diffs = []
    for seed in range(24):
        positions = np.random.default_rng(100 + seed).uniform(0, 5, (10, 2))

        def rounds(env, medium):
            for r in range(10):
                for i in range(10):
                    medium.radio(i).send((r, i), 50)
                yield env.timeout(1.0)

        row = []
        for backend in ("ns3", "netsim"):
            counts, _ = _counts(backend, positions, rounds, until=10.0, seed=seed)
            row.append([counts["frames"], counts["drops_mac_give_up"], counts["receptions"]])
        diffs.append(np.subtract(*row))
    diffs = np.asarray(diffs, float)
    mean = diffs.mean(axis=0)
    half = 2.07 * diffs.std(axis=0, ddof=1) / math.sqrt(len(diffs))  # t(23), 95%
    # Every interval holds 0 (about 91 frames, 9 give-ups and 590 receptions per world).
    assert np.all(np.abs(mean) <= half + 1e-9), (mean, half)


@needs_ns3
def test_bernoulli_loss_drops_frames_and_a_message_needs_all_of_its_frames():
    n = 300

    def stream(env, medium):
        for k in range(n):
            medium.radio(0).send(k, 300)  # three frames
            yield env.timeout(0.05)

    counts, _ = _counts("ns3", [[0, 0], [10, 0]], stream, until=n * 0.05 + 0.1,
                        mapping={"loss": {"model": "bernoulli", "p": 0.2}})  # fmt: skip
    # A message survives with 0.8^3 = 0.512; a lost one is counted once, as loss.
    assert abs(counts["receptions"] / n - 0.512) <= 4 * math.sqrt(0.512 * 0.488 / n)
    assert counts["receptions"] + counts["drops_loss"] == n
    assert counts["frames"] == 3 * n


@needs_ns3
def test_an_agent_run_over_lrwpan_in_ns3_is_repeatable_with_consistent_counters():
    from edcbba.experiment import expand
    from edcbba.scenario import parse_scenario
    from edcbba.simulate import simulate

    text = """
name: over-ns3-lrwpan
seed: 3
world: {area_m: [150, 150], agents: {count: 6, placement: chained, link_range_m: 60},
        tasks: {count: 10}}
algorithm: {protocol: ed-cbba, bundle_size: 2}
channel: {preset: 802.15.4-ns3, backend: ns3}
"""
    spec = expand(parse_scenario(text))[0]
    out = simulate(spec)
    again = simulate(spec)
    assert out.channel == again.channel and out.log == again.log
    c = out.channel
    assert c["frames"] >= c["transmissions"] > 0 and c["receptions"] > 0
    drops = sum(v for k, v in c.items() if k.startswith("drops_") and "superseded" not in k
                and "give_up" not in k)  # fmt: skip
    # Every receiver of every message that left the air whole: delivered or dropped once.
    assert c["receptions"] + drops <= c["transmissions"] * 5
    assert c["receptions"] + drops >= (c["transmissions"] - c["drops_mac_give_up"]) * 5


@pytest.mark.parametrize(
    ("mapping", "key"),
    [
        (
            {
                "preset": "wifi-6mbps",
                "phy": {"error_model": "threshold", "chunks": "starts_and_end"},
            },
            "phy.chunks",
        ),
        (
            {
                "preset": "802.15.4",
                "phy": {"error_model": "threshold", "mode": None, "arrival_order": "distance"},
            },
            "phy.arrival_order",
        ),
        ({"preset": "wifi-6mbps", "mac": {"rx_turnaround_s": 1e-4}}, "mac.rx_turnaround_s"),
    ],
)
def test_the_ns3_receiver_keys_are_unread_where_the_model_does_not_use_them(mapping, key):
    from netsim.readers import unread_keys

    assert key in unread_keys(mapping)


def test_arrival_order_by_distance_with_preamble_detection_is_refused():
    with pytest.raises(ChannelConfigError, match="arrival_order='distance'.*allowed.*sender"):
        channel_config_from_mapping({"preset": "wifi-6mbps", "phy": {"arrival_order": "distance"}})

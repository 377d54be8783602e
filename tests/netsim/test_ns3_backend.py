"""ns-3 as a channel backend (`netsim.ns3`): its rules, its timing, its counters.

The tests that run ns-3 skip, with the reason, where ns-3 3.37 or a compiler is absent
(``apt-get install libns3-dev libns3.37 g++``; `.ci/run` installs them).
"""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from netsim import ChannelConfigError, Medium, channel_config_from_mapping
from netsim.ns3 import INSTALL, Ns3Medium, Ns3Unavailable, bridge_binary
from tests.ns3_available import needs_ns3

WIFI = {"preset": "wifi-6mbps", "backend": "ns3", "mac": {"post_backoff": True, "sense_delay_s": 4e-6}}


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ({"reception": "unit_disk"}, "channel.reception = 'unit_disk'"),
        ({"mac": {"kind": "jitter"}}, "channel.mac.kind = 'jitter'"),
        ({"phy": {"fading": "rayleigh"}}, "channel.phy.fading = 'rayleigh'"),
        ({"phy": {"error_model": "threshold"}}, "channel.phy.error_model = 'threshold'"),
        ({"loss": {"model": "gilbert_elliott"}}, "channel.loss.model = 'gilbert_elliott'"),
        ({"mac": {"cw_min": 31}}, "channel.mac.cw_min = 31"),
        ({"max_frame_bytes": 500}, "channel.max_frame_bytes = 500"),
        ({"mac": {"post_backoff": False}}, "channel.mac.post_backoff = False"),
        ({"mac": {"sense_delay_s": 0.0}}, "channel.mac.sense_delay_s = 0.0"),
    ],
)
def test_a_setting_ns3_cannot_express_is_refused_naming_the_key(extra, key):
    mapping = {**WIFI, **extra}
    if "mac" in extra:
        mapping["mac"] = {**WIFI["mac"], **extra["mac"]}
    with pytest.raises(ChannelConfigError, match=f"{key}.*the ns-3 backend cannot express it"):
        channel_config_from_mapping(mapping)


def test_a_missing_compiler_names_the_apt_command(monkeypatch, tmp_path):
    monkeypatch.setenv("NETSIM_NS3_CACHE", str(tmp_path))
    monkeypatch.setenv("CXX", "no-such-compiler-here")
    with pytest.raises(Ns3Unavailable, match="apt-get install libns3-dev libns3.37 g"):
        bridge_binary()
    assert INSTALL in str(pytest.raises(Ns3Unavailable, bridge_binary).value)


def _medium(positions, reactive=False, mapping=WIFI, seed=1):
    env = simpy.Environment()
    config = channel_config_from_mapping(mapping)
    medium = Ns3Medium(env, config, np.asarray(positions, float), np.random.default_rng(seed),
                       reactive=reactive)  # fmt: skip
    return env, medium


@needs_ns3
def test_one_frame_arrives_after_access_airtime_and_flight_where_ns3_delivers_it():
    env, medium = _medium([[0, 0], [10, 0], [300, 0]])
    radios = [medium.radio(i) for i in range(3)]
    got = []

    def listen():
        yield radios[1].arrival()
        got.extend(radios[1].take_arrived())

    env.process(listen())
    radios[0].send("hello", 100)
    env.run(until=0.01)
    medium.close()
    (delivery,) = got
    assert delivery.payload == "hello" and delivery.sender == 0
    counts = medium.counts()
    airtime = 208e-6  # 20 us preamble + ceil((136 * 8 + 22) / 24) symbols of 4 us
    assert counts["airtime_s"] == pytest.approx(airtime, abs=1e-9)
    # DCF access (DIFS and the initial backoff), the airtime, then 10 m of flight.
    access = delivery.arrival_s - airtime - 10 / 299792458
    assert 34e-6 - 1e-9 <= access <= 34e-6 + 15 * 9e-6 + 1e-9
    # Sent when its frame started, as netsim has it.
    assert delivery.sent_s == pytest.approx(access, abs=1e-9)
    assert counts["frames"] == 1 and counts["bytes_sent"] == 136
    assert counts["receptions"] == 1
    # The node at 300 m: below the sensitivity, which YANS does not deliver at all.
    assert counts["receptions"] + sum(v for k, v in counts.items() if k.startswith("drops_")) == 2


@needs_ns3
def test_synchronised_rounds_collide_in_ns3_as_in_netsim_with_post_backoff():
    positions = [[0, 0], [10, 0], [20, 0], [30, 0]]

    def rounds(medium, env):
        radios = [medium.radio(i) for i in range(4)]

        def proc():
            for r in range(5):
                for i, radio in enumerate(radios):
                    radio.send((r, i), 300)
                yield env.timeout(1.0)

        env.process(proc())
        env.run(until=5.0)
        return medium.counts()

    env, ns3 = _medium(positions)
    real = rounds(ns3, env)
    ns3.close()
    env = simpy.Environment()
    config = channel_config_from_mapping(
        {"preset": "wifi-6mbps", "mac": {"post_backoff": True, "sense_delay_s": 4e-6}}
    )
    model = rounds(Medium(env, config, np.asarray(positions, float), np.random.default_rng(1)), env)
    # After the first round every backoff is spent: all four start a DIFS after the
    # round's start and hear nothing (half duplex), in both.
    assert real["frames"] == model["frames"] == 20
    assert real["drops_half_duplex"] == model["drops_half_duplex"] == 4 * 4 * 3
    assert real["receptions"] <= 12 and model["receptions"] <= 12


@needs_ns3
def test_reactive_mode_never_delivers_into_the_past_and_runs_are_repeatable():
    def run(seed):
        env, medium = _medium([[0, 0], [15, 0], [30, 0]], reactive=True, seed=seed)
        radios = [medium.radio(i) for i in range(3)]
        log = []

        def echo(i):
            # Answer every message at once: the reply is sent at the delivery's instant.
            while env.now < 0.5:
                yield radios[i].arrival()
                for d in radios[i].take_arrived():
                    assert d.arrival_s <= env.now + 1e-12
                    log.append((round(env.now, 9), i, d.sender, d.payload))
                    if isinstance(d.payload, int) and d.payload < 6:
                        radios[i].send(d.payload + 1, 60)

        for i in range(3):
            env.process(echo(i))
        radios[0].send(0, 60)
        env.run(until=0.5)
        medium.close()
        return log, medium.counts()

    first, counts = run(3)
    again, counts_again = run(3)
    assert first == again and counts == counts_again
    assert len(first) >= 6 and max(p for *_, p in first) == 6
    times = [t for t, *_ in first]
    assert times == sorted(times)


@needs_ns3
def test_an_agent_run_over_ns3_completes_with_consistent_counters():
    from edcbba.experiment import expand
    from edcbba.scenario import parse_scenario
    from edcbba.simulate import simulate

    text = """
name: over-ns3
seed: 2
world: {area_m: [120, 120], agents: {count: 6, placement: chained, link_range_m: 40},
        tasks: {count: 10}}
algorithm: {protocol: ed-cbba, bundle_size: 2}
channel: {preset: wifi-6mbps, backend: ns3,
          mac: {post_backoff: true, access_jitter_s: 0.005, sense_delay_s: 4.0e-6}}
"""
    spec = expand(parse_scenario(text))[0]
    out = simulate(spec)
    again = simulate(spec)
    assert out.channel == again.channel and out.log == again.log
    c = out.channel
    assert c["frames"] == out.log.total.broadcasts > 0
    drops = sum(v for k, v in c.items() if k.startswith("drops_") and "superseded" not in k
                and "give_up" not in k)  # fmt: skip
    assert c["receptions"] + drops == c["frames"] * 5


@needs_ns3
def test_with_send_jitter_synchronised_rounds_get_through_in_both_backends():
    positions = [[0, 0], [10, 0], [20, 0], [30, 0]]
    mapping = {"preset": "wifi-6mbps", "mac": {"post_backoff": True, "access_jitter_s": 0.01,
                                               "sense_delay_s": 4e-6}}

    def rounds(medium, env):
        radios = [medium.radio(i) for i in range(4)]

        def proc():
            for r in range(20):
                for i, radio in enumerate(radios):
                    radio.send((r, i), 300)
                yield env.timeout(1.0)

        env.process(proc())
        env.run(until=20.0)
        return medium.counts()

    env, ns3 = _medium(positions, mapping={**mapping, "backend": "ns3"})
    real = rounds(ns3, env)
    ns3.close()
    env = simpy.Environment()
    config = channel_config_from_mapping(mapping)
    model = rounds(Medium(env, config, np.asarray(positions, float), np.random.default_rng(1)), env)
    # 80 frames, 240 possible receptions: a 10 ms spread leaves few collisions (a frame
    # is 0.5 ms long), in both; the two agree within a few frames' worth.
    assert real["frames"] == model["frames"] == 80
    assert real["receptions"] > 200 and model["receptions"] > 200
    assert abs(real["receptions"] - model["receptions"]) <= 15


@needs_ns3
def test_a_mission_flies_over_ns3_with_positions_pushed_per_frame():
    from edcbba.experiment import expand
    from edcbba.scenario import parse_scenario
    from edcbba.simulate import simulate

    text = """
name: mission-over-ns3
seed: 5
world: {area_m: [200, 200], agents: {count: 5, placement: uniform, speed_mps: 5},
        tasks: {count: 6, duration_s: 2}}
algorithm: {protocol: cbba, bundle_size: 2}
channel: {preset: wifi-6mbps, backend: ns3,
          mac: {post_backoff: true, access_jitter_s: 0.005, sense_delay_s: 4.0e-6}}
mission: {duration_s: 40}
events: [{at_s: 10, kind: task_arrival, count: 2}]
"""
    out = simulate(expand(parse_scenario(text))[0])
    c = out.channel
    assert c["receptions"] > 0 and c["topology_changes"] > 0
    assert (~np.isnan(out.mission.record.completed_s)).sum() >= 6
    drops = sum(v for k, v in c.items() if k.startswith("drops_") and "superseded" not in k
                and "give_up" not in k)  # fmt: skip
    assert c["receptions"] + drops == c["frames"] * (out.world.n_agents - 1)

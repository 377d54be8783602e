"""channel_config_from_mapping: presets, overrides, and errors that name the key."""

import math

import numpy as np
import pytest
import simpy

from netsim import ChannelConfigError, LossConfig, Medium, channel_config_from_mapping


@pytest.mark.parametrize(
    ("mapping", "key"),
    [
        ({"range_m": 10, "interference_range_m": 5}, "channel.interference_range_m=5"),
        ({"range_m": 10, "detection_range_m": 5}, "channel.detection_range_m=5"),
        ({"bitrate_bps": 0}, "channel.bitrate_bps=0"),
        ({"bitrate_bps": -1}, "channel.bitrate_bps=-1"),
        ({"phy": {"bandwidth_hz": 0}}, "channel.phy.bandwidth_hz=0"),
        ({"phy": {"sensitivity_dbm": "low"}}, "channel.phy.sensitivity_dbm='low'"),
        ({"phy": {"sensitivity_dbm": math.nan}}, "channel.phy.sensitivity_dbm=nan"),
        ({"phy": {"path_loss": "two_ray"}}, "channel.phy.path_loss='two_ray'"),
        ({"phy": {"fading": "rician"}}, "channel.phy.fading='rician'"),
        ({"mac": {"kind": "tdma"}}, "channel.mac.kind='tdma'"),
        ({"mac": {"cw_min": -1}}, "channel.mac.cw_min=-1"),
        ({"mac": {"min_be": 5, "max_be": 3}}, "channel.mac.max_be=3"),
        ({"reception": "perfect"}, "channel.reception='perfect'"),
        ({"preset": "bluetooth"}, "channel.preset='bluetooth'"),
        ({"header_bytes": 10, "max_frame_bytes": 10}, "channel.max_frame_bytes=10"),
        ({"loss": {"model": "bernoulli", "p": 1.5}}, "channel.loss.p=1.5"),
        ({"rnage_m": 10}, "channel.rnage_m is not a known key"),
        ({"mac": {"cwmin": 3}}, "channel.mac.cwmin is not a known key"),
    ],
)
def test_bad_setting_names_the_dotted_key(mapping, key):
    with pytest.raises(ChannelConfigError) as info:
        channel_config_from_mapping({"channel": mapping})
    assert str(info.value).startswith(key), str(info.value)
    assert isinstance(info.value, ValueError)


def test_unknown_key_lists_allowed_keys():
    with pytest.raises(ChannelConfigError, match="allowed: .*cw_min"):
        channel_config_from_mapping({"mac": {"cwmin": 3}})


def test_preset_fills_defaults_and_explicit_keys_override():
    cfg = channel_config_from_mapping({"preset": "wifi-6mbps"})
    assert (cfg.bitrate_bps, cfg.header_bytes, cfg.reception) == (6e6, 36, "sinr")
    assert (cfg.mac.kind, cfg.mac.cw_min, cfg.phy.preamble_detection_dbm) == ("csma", 15, -82.0)
    cfg = channel_config_from_mapping(
        {"channel": {"preset": "wifi-6mbps", "mac": {"cw_min": 31}, "phy": {"exponent": 2.5}}}
    )
    assert (cfg.mac.cw_min, cfg.mac.kind, cfg.mac.difs_s) == (31, "csma", 34e-6)
    assert (cfg.phy.exponent, cfg.phy.tx_power_dbm) == (2.5, 16.0206)
    cfg = channel_config_from_mapping({"preset": "802.15.4"})
    assert (cfg.max_frame_bytes, cfg.mac.kind, cfg.fragment_sizes(160)) == (
        127,
        "csma_802154",
        [127, 55],
    )
    cfg = channel_config_from_mapping({"preset": "lora-sf7"})
    assert cfg.bitrate_bps == pytest.approx(5468.75)
    assert cfg.frame_airtime_s(20) == pytest.approx(56.6e-3, abs=0.1e-3)  # Semtech: 56.6 ms


def test_empty_mapping_is_the_default_level():
    cfg = channel_config_from_mapping({})
    assert cfg.is_default_level()
    assert cfg.loss == LossConfig()
    assert cfg.effective_detection_range_m == cfg.effective_interference_range_m == 10.0


def medium_for(mapping, positions, seed=0):
    env = simpy.Environment()
    medium = Medium(
        env, channel_config_from_mapping(mapping), np.asarray(positions, float),
        np.random.default_rng(seed),
    )
    return env, medium


def test_fragmented_message_is_lost_if_any_fragment_is_lost():
    # 802.15.4 preset with unit-disk reception and Bernoulli loss: a 160-byte
    # message is 2 frames, so it survives with probability (1 - p)^2.
    p = 0.2
    env, medium = medium_for(
        {"preset": "802.15.4", "reception": "unit_disk", "range_m": 50,
         "loss": {"model": "bernoulli", "p": p}},
        [[0, 0], [1, 0]],
    )
    n_msgs = 3000

    def talk():
        radio = medium.radio(0)
        for k in range(n_msgs):
            radio.send(k, 160)
            yield radio.when_idle()

    env.process(talk())
    env.run()
    c = medium.counts()
    assert (c["transmissions"], c["frames"]) == (n_msgs, 2 * n_msgs)
    assert c["bytes_sent"] == n_msgs * (127 + 55)
    ratio = c["receptions"] / n_msgs
    assert abs(ratio - (1 - p) ** 2) <= 4 * math.sqrt(0.64 * 0.36 / n_msgs)
    assert c["receptions"] + c["drops_loss"] == n_msgs
    got = medium.radio(1).take_arrived()
    assert all(d.size_bytes == 160 for d in got)


def test_802154_gives_up_after_max_backoffs_plus_one_busy_ccas():
    env, medium = medium_for(
        {"preset": "802.15.4", "reception": "unit_disk", "range_m": 50,
         "max_frame_bytes": None, "bitrate_bps": 250.0},
        [[0, 0], [1, 0]],
    )

    def script():
        medium.radio(0).send("long", 1000)  # 32 s on the air at 250 bps
        yield env.timeout(0.01)
        medium.radio(1).send("blocked", 10)

    env.process(script())
    env.run()
    c = medium.counts()
    assert c["drops_mac_give_up"] == 1
    assert c["transmissions"] == 1


def test_newer_message_supersedes_one_not_yet_on_the_air():
    env, medium = medium_for({"preset": "wifi-6mbps"}, [[0, 0], [1, 0]])
    medium.radio(0).send("old", 50)
    medium.radio(0).send("new", 50)  # both in DCF access: the new one replaces it
    env.run()
    assert [d.payload for d in medium.radio(1).take_arrived()] == ["new"]
    c = medium.counts()
    assert (c["drops_superseded"], c["transmissions"], c["receptions"]) == (1, 1, 1)


def test_synchronised_starts_without_mac_all_collide_and_jitter_fixes_it():
    positions = np.random.default_rng(1).uniform(0, 1, (5, 2))
    env, medium = medium_for({"reception": "unit_disk"}, positions)
    for node in range(5):
        medium.radio(node).send(node, 50)
    env.run()
    c = medium.counts()
    assert c["receptions"] == 0
    assert c["drops_half_duplex"] + c["drops_collision"] == 5 * 4
    env, medium = medium_for(
        {"reception": "unit_disk", "mac": {"kind": "jitter", "jitter_s": 1.0}}, positions
    )
    for node in range(5):
        medium.radio(node).send(node, 50)
    env.run()
    assert medium.counts()["receptions"] == 5 * 4


def test_counters_add_up_and_are_plain_scalars():
    positions = np.random.default_rng(2).uniform(0, 60, (15, 2))
    env, medium = medium_for(
        {"preset": "wifi-6mbps", "phy": {"fading": "rayleigh", "shadowing_sigma_db": 4.0},
         "loss": {"model": "bernoulli", "p": 0.1}},
        positions,
    )

    def talk(node):
        for k in range(30):
            medium.radio(node).send(k, 120)
            yield env.timeout(2e-4 * (1 + node % 4))

    for node in range(15):
        env.process(talk(node))
    env.run()
    c = medium.counts()
    assert all(type(v) in (int, float) for v in c.values())
    reasons = ["drops_range", "drops_sensitivity", "drops_half_duplex", "drops_collision",
               "drops_sinr", "drops_loss"]
    assert c["receptions"] + sum(c[k] for k in reasons) == 14 * c["transmissions"]
    assert c["transmissions"] + c["drops_superseded"] == 15 * 30
    assert 0.0 < c["busy_fraction"] <= 1.0
    assert c["airtime_s"] >= c["busy_fraction"] * env.now


def test_contention_level_streams_do_not_disturb_loss_draws():
    # Same loss stream layout: with ideal reception, a jitter MAC and no contention
    # (one sender), the loss outcomes equal the default level's.
    pos = [[0, 0], [1, 0], [2, 0]]
    loss = {"model": "bernoulli", "p": 0.4}
    out = []
    for mac in ("none", "jitter"):
        env, medium = medium_for({"range_m": 5, "loss": loss, "mac": {"kind": mac}}, pos, seed=9)

        def talk(medium=medium, env=env):
            for k in range(200):
                medium.radio(0).send(k, 10)
                yield env.timeout(0.1)

        env.process(talk())
        env.run()
        out.append([[d.payload for d in medium.radio(b).take_arrived()] for b in (1, 2)])
    assert out[0] == out[1]

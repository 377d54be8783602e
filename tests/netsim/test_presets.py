"""Named presets: the defaults they fill in and how explicit keys override them."""

import pytest

from netsim import PRESETS, MacConfig, channel_config_from_mapping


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


def test_every_preset_builds_and_uses_only_known_mac_keys():
    known = set(MacConfig.__dataclass_fields__)
    for name, preset in PRESETS.items():
        channel_config_from_mapping({"preset": name})
        assert set(preset.get("mac", {})) <= known, name

"""Configuration dataclasses and channel_config_from_mapping: values, keys, errors."""

import math

import pytest

from netsim import ChannelConfig, ChannelConfigError, LossConfig, channel_config_from_mapping


@pytest.mark.parametrize("p", [-0.1, 1.0, 1.5, math.nan])
def test_bernoulli_p_outside_unit_interval_names_p(p):
    with pytest.raises(ValueError, match=r"^p="):
        LossConfig(model="bernoulli", p=p)


def test_unknown_model_names_model():
    with pytest.raises(ValueError, match="model='rayleigh'"):
        LossConfig(model="rayleigh")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("p_good_to_bad", -0.01),
        ("p_good_to_bad", 1.01),
        ("p_bad_to_good", 0.0),
        ("p_bad_to_good", 1.2),
        ("loss_good", -1.0),
        ("loss_bad", 2.0),
    ],
)
def test_gilbert_elliott_fields_validated(field, value):
    with pytest.raises(ValueError, match=f"{field}="):
        LossConfig(model="gilbert_elliott", **{field: value})


def test_non_numeric_value_rejected_with_field_name():
    with pytest.raises(ValueError, match="p='0.1'"):
        LossConfig(model="bernoulli", p="0.1")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("range_m", 0.0),
        ("range_m", -5.0),
        ("bitrate_bps", 0.0),
        ("bitrate_bps", -1.0),
        ("bitrate_bps", math.inf),
        ("preamble_s", -1e-6),
        ("propagation_speed_mps", 0.0),
    ],
)
def test_channel_fields_validated(field, value):
    with pytest.raises(ValueError, match=f"{field}={value!r}"):
        ChannelConfig(**{field: value})


def test_error_message_states_allowed_range():
    with pytest.raises(ValueError, match=r"outside the allowed range \(0.0, inf\]"):
        ChannelConfig(range_m=0.0)


def test_loss_must_be_loss_config():
    with pytest.raises(ValueError, match="loss="):
        ChannelConfig(loss={"model": "none"})


def test_configs_are_frozen_and_hashable():
    config = ChannelConfig()
    with pytest.raises(AttributeError):
        config.range_m = 5.0  # type: ignore[misc]
    assert hash(config) == hash(ChannelConfig())


def test_mean_loss_per_model():
    assert LossConfig().mean_loss() == 0.0
    assert LossConfig(model="bernoulli", p=0.2).mean_loss() == 0.2
    ge = LossConfig(
        model="gilbert_elliott", p_good_to_bad=0.1, p_bad_to_good=0.3, loss_good=0.02, loss_bad=0.8
    )
    # pi_b = 0.1 / 0.4 = 0.25
    assert ge.mean_loss() == pytest.approx(0.25 * 0.8 + 0.75 * 0.02)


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


def test_empty_mapping_is_the_default_level():
    cfg = channel_config_from_mapping({})
    assert cfg.is_default_level()
    assert cfg.loss == LossConfig()
    assert cfg.effective_detection_range_m == cfg.effective_interference_range_m == 10.0

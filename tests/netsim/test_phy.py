"""Path loss, received power and fading (netsim.phy)."""

import math

import numpy as np
import pytest

from netsim import ChannelConfig, PhyConfig
from netsim.phy import FADINGS, SPEED_OF_LIGHT_MPS, mean_rx_power_mw, path_loss_db


def test_speed_of_light_is_the_default_propagation_speed():
    assert SPEED_OF_LIGHT_MPS == 299_792_458.0
    assert ChannelConfig().propagation_speed_mps == SPEED_OF_LIGHT_MPS


def test_log_distance_loss_and_clamp_below_the_reference_distance():
    phy = PhyConfig(exponent=3.0, reference_loss_db=46.6777, reference_distance_m=1.0)
    loss = path_loss_db(phy, np.array([0.1, 1.0, 10.0, 100.0]))
    assert loss.tolist() == pytest.approx([46.6777, 46.6777, 76.6777, 106.6777])


def test_friis_loss():
    phy = PhyConfig(path_loss="friis", frequency_hz=5.15e9, system_loss=2.0)
    wavelength = 299_792_458.0 / 5.15e9
    expected = 20 * math.log10(4 * math.pi * 30.0 / wavelength) + 10 * math.log10(2.0)
    assert float(path_loss_db(phy, 30.0)) == pytest.approx(expected)


def test_mean_power_is_symmetric_with_shadowing_and_zero_on_the_diagonal():
    d = np.array([[0.0, 10.0, 20.0], [10.0, 0.0, 15.0], [20.0, 15.0, 0.0]])
    power = mean_rx_power_mw(PhyConfig(shadowing_sigma_db=6.0), d, np.random.default_rng(1))
    assert np.array_equal(power, power.T)
    assert np.all(np.diag(power) == 0.0)
    assert not power.flags.writeable
    plain = mean_rx_power_mw(PhyConfig(), d, np.random.default_rng(1))
    assert not np.array_equal(power, plain)


def test_no_fading_returns_the_mean_power_and_draws_nothing():
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    power = np.array([1.0, 2.0])
    assert FADINGS["none"](PhyConfig()).apply(power, rng) is power
    assert rng.bit_generator.state == state


@pytest.mark.parametrize("fading", ["rayleigh", "nakagami"])
def test_fading_gain_has_mean_one(fading):
    rng = np.random.default_rng(2)
    model = FADINGS[fading](PhyConfig(fading=fading, nakagami_m=2.0))
    gains = model.apply(np.ones(200_000), rng)
    assert gains.mean() == pytest.approx(1.0, abs=0.01)


def test_phy_config_has_no_path_loss_method_of_its_own():
    assert not hasattr(PhyConfig, "path_loss_db")

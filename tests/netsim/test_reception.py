"""Reception models: ideal, unit disk, SINR, and their shared thresholds."""

import numpy as np
import pytest

from netsim import PhyConfig
from netsim.phy import db_to_linear, dbm_to_mw, mean_rx_power_mw
from netsim.reception import SinrThresholds


def test_synchronised_starts_without_mac_all_collide(medium_for):
    positions = np.random.default_rng(1).uniform(0, 1, (5, 2))
    env, medium = medium_for({"reception": "unit_disk"}, positions)
    for node in range(5):
        medium.radio(node).send(node, 50)
    env.run()
    c = medium.counts()
    assert c["receptions"] == 0
    assert c["drops_half_duplex"] + c["drops_collision"] == 5 * 4


def test_ideal_reception_with_a_mac_never_collides(medium_for):
    positions = np.random.default_rng(1).uniform(0, 1, (5, 2))
    env, medium = medium_for({"reception": "ideal", "mac": {"kind": "jitter"}}, positions)
    for node in range(5):
        medium.radio(node).send(node, 50)
    env.run()
    c = medium.counts()
    assert (c["receptions"], c["drops_collision"], c["drops_half_duplex"]) == (20, 0, 0)


def test_sinr_thresholds_with_preamble_detection():
    phy = PhyConfig(sensitivity_dbm=-101.0, preamble_detection_dbm=-82.0,
                    preamble_detection_snr_db=4.0, sinr_threshold_db=3.0)
    th = SinrThresholds.from_phy(phy)
    assert (th.rx_floor_dbm, th.link_snr_db) == (-82.0, 4.0)
    assert th.preamble_snr == db_to_linear(4.0)
    assert th.sinr == db_to_linear(3.0)
    assert th.noise_mw == dbm_to_mw(phy.noise_dbm())
    assert th.cca_mw == dbm_to_mw(phy.cca_threshold_dbm)


def test_sinr_thresholds_without_preamble_detection():
    phy = PhyConfig(sensitivity_dbm=-95.0, preamble_detection_dbm=None, sinr_threshold_db=2.0)
    th = SinrThresholds.from_phy(phy)
    assert (th.rx_floor_dbm, th.link_snr_db, th.preamble_snr) == (-95.0, 2.0, None)


def test_sinr_neighbours_are_the_pairs_passing_the_thresholds(medium_for):
    positions = np.random.default_rng(3).uniform(0, 120, (12, 2))
    _, medium = medium_for({"preset": "wifi-6mbps"}, positions)
    phy = medium.config.phy
    th = SinrThresholds.from_phy(phy)
    # No shadowing in this preset, so the stream given is not drawn from.
    power = mean_rx_power_mw(phy, medium.distances_m, np.random.default_rng(0))
    expected = (power >= dbm_to_mw(th.rx_floor_dbm)) & (
        power >= th.noise_mw * db_to_linear(th.link_snr_db)
    )
    np.fill_diagonal(expected, False)
    for node in range(12):
        assert medium.neighbours(node).tolist() == np.flatnonzero(expected[node]).tolist()


@pytest.mark.parametrize("reception", ["unit_disk", "sinr"])
def test_half_duplex_sender_loses_the_frame_it_was_receiving(medium_for, reception):
    mapping = {"preset": "wifi-6mbps", "reception": reception, "mac": {"kind": "none"}}
    env, medium = medium_for(mapping, [[0, 0], [5, 0]])

    def script():
        medium.radio(0).send("long", 1000)
        yield env.timeout(1e-4)
        medium.radio(1).send("short", 10)

    env.process(script())
    env.run()
    c = medium.counts()
    assert c["drops_half_duplex"] == 2
    assert c["receptions"] == 0

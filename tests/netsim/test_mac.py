"""Medium access: none, jitter, 802.11 broadcast DCF, 802.15.4 CSMA-CA."""

import numpy as np
import pytest


def test_802154_gives_up_after_max_backoffs_plus_one_busy_ccas(medium_for):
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


def test_jitter_spreads_synchronised_starts_so_all_are_received(medium_for):
    # Without a MAC these five starts all collide (see test_reception).
    positions = np.random.default_rng(1).uniform(0, 1, (5, 2))
    env, medium = medium_for(
        {"reception": "unit_disk", "mac": {"kind": "jitter", "jitter_s": 1.0}}, positions
    )
    for node in range(5):
        medium.radio(node).send(node, 50)
    env.run()
    assert medium.counts()["receptions"] == 5 * 4


def test_jitter_delays_only_the_first_fragment(medium_for):
    # 802.15.4 frames: a 160-byte message is two frames sent back to back, so the
    # second starts right when the first ends, whatever the jitter.
    env, medium = medium_for(
        {"preset": "802.15.4", "reception": "unit_disk", "range_m": 50,
         "mac": {"kind": "jitter", "jitter_s": 0.5}},
        [[0, 0], [1, 0]],
    )
    medium.radio(0).send("m", 160)
    env.run()
    (delivery,) = medium.radio(1).take_arrived()
    airtime = medium.airtime_s(160)
    assert delivery.arrival_s - delivery.sent_s == pytest.approx(airtime + 1 / 299_792_458.0)

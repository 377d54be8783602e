"""Contention transmitter: the one-message queue, supersession and fragmentation."""

import math


def test_fragmented_message_is_lost_if_any_fragment_is_lost(medium_for):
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


def test_newer_message_supersedes_one_not_yet_on_the_air(medium_for):
    env, medium = medium_for({"preset": "wifi-6mbps"}, [[0, 0], [1, 0]])
    medium.radio(0).send("old", 50)
    medium.radio(0).send("new", 50)  # both in DCF access: the new one replaces it
    env.run()
    assert [d.payload for d in medium.radio(1).take_arrived()] == ["new"]
    c = medium.counts()
    assert (c["drops_superseded"], c["transmissions"], c["receptions"]) == (1, 1, 1)

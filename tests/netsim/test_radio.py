"""Radio, ChannelCounters and the arrival event."""

import numpy as np
import pytest
import simpy


def test_counters_add_up_and_are_plain_scalars(medium_for):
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


def two_nodes(make_medium):
    """A sender and a receiver 1 m apart on the default level."""
    return make_medium([[0.0, 0.0], [1.0, 0.0]])


def test_arrival_pending_event_is_reused(make_medium):
    env, medium = two_nodes(make_medium)
    radio = medium.radio(1)
    first = radio.arrival()
    assert not first.triggered
    assert radio.arrival() is first


def test_arrival_on_a_non_empty_inbox_is_already_triggered_and_removes_nothing(make_medium):
    env, medium = two_nodes(make_medium)
    medium.radio(0).send("x", 10)
    env.run()
    radio = medium.radio(1)
    event = radio.arrival()
    assert event.triggered
    assert [d.payload for d in radio.inbox] == ["x"]
    assert [d.payload for d in radio.take_arrived()] == ["x"]
    assert not radio.arrival().triggered


def test_arrival_fires_after_a_delivery_without_taking_it(make_medium):
    env, medium = two_nodes(make_medium)
    radio = medium.radio(1)
    woke = []

    def receiver():
        yield radio.arrival()
        woke.append((env.now, [d.payload for d in radio.inbox]))
        woke.append(radio.take_arrived())

    def sender():
        yield env.timeout(0.5)
        medium.radio(0).send("hello", 10)

    env.process(receiver())
    env.process(sender())
    env.run()
    (now, waiting), (delivery,) = woke
    assert waiting == ["hello"]
    assert now == delivery.arrival_s


def test_arrival_succeeds_one_event_after_the_delivery_as_a_store_get_would(make_medium):
    env, medium = two_nodes(make_medium)
    radio = medium.radio(1)
    event = radio.arrival()
    medium.radio(0).send("x", 10)
    env.step()  # the frame-end event: delivery into the inbox
    assert len(radio.inbox) == 1 and not event.triggered
    env.step()  # one zero-delay hop later
    assert event.triggered

    # With a simpy.Store the getter is likewise triggered when the put is processed.
    env = simpy.Environment()
    store = simpy.Store(env)
    getter = store.get()
    store.put("x")
    assert not getter.triggered
    env.step()
    assert getter.triggered


def test_inbox_drained_before_the_hop_leaves_the_event_pending(make_medium):
    env, medium = two_nodes(make_medium)
    radio = medium.radio(1)
    event = radio.arrival()
    medium.radio(0).send("x", 10)
    env.step()
    assert len(radio.take_arrived()) == 1
    env.run()
    assert not event.triggered
    assert radio.arrival() is event


def test_radio_send_rejects_bad_sizes_on_every_level(medium_for):
    for mapping in ({}, {"preset": "wifi-6mbps"}):
        _, medium = medium_for(mapping, [[0.0, 0.0], [1.0, 0.0]])
        with pytest.raises(ValueError, match="size_bytes=-1"):
            medium.radio(0).send("x", -1)
        with pytest.raises(TypeError):
            medium.radio(0).send("x", 2.5)

import numpy as np
import pytest

C_MPS = 299_792_458.0


def test_airtime_formula(make_medium):
    _, medium = make_medium([[0.0, 0.0]], bitrate_bps=6e6, preamble_s=20e-6)
    assert medium.airtime_s(0) == pytest.approx(20e-6)
    # 136-byte 802.11a frame: 20 us + 8*136/6e6 = 201.33 us
    assert medium.airtime_s(136) == pytest.approx(20e-6 + 8 * 136 / 6e6)
    _, medium = make_medium([[0.0, 0.0]], bitrate_bps=250_000.0)
    assert medium.airtime_s(127) == pytest.approx(4.064e-3)


def test_two_node_arrival_is_sent_plus_airtime_plus_distance_over_c(make_medium):
    distance_m = 299.792458  # exactly 1 us of propagation
    env, medium = make_medium(
        [[0.0, 0.0], [distance_m, 0.0]], range_m=1000.0, bitrate_bps=250_000.0, preamble_s=5e-4
    )
    woke = []

    def sender():
        yield env.timeout(1.0)
        medium.radio(0).send("hello", 100)

    def receiver():
        radio = medium.radio(1)
        yield radio.arrival()
        (delivery,) = radio.take_arrived()
        woke.append((env.now, delivery))

    env.process(sender())
    env.process(receiver())
    env.run()
    (now, delivery) = woke[0]
    expected = 1.0 + 5e-4 + 8 * 100 / 250_000.0 + 1e-6
    assert delivery.arrival_s == pytest.approx(expected, abs=1e-12)
    assert now == delivery.arrival_s
    assert (delivery.sender, delivery.receiver, delivery.payload, delivery.size_bytes) == (
        0,
        1,
        "hello",
        100,
    )
    assert delivery.sent_s == 1.0
    counts = medium.counts()
    # The first six keys; the others are checked elsewhere.
    assert {k: counts[k] for k in list(counts)[:6]} == {
        "transmissions": 1,
        "bytes_sent": 100,
        "airtime_s": pytest.approx(5e-4 + 3.2e-3),
        "receptions": 1,
        "drops_range": 0,
        "drops_loss": 0,
    }


def test_each_receiver_gets_its_own_arrival_time(make_medium):
    env, medium = make_medium(
        [[0.0, 0.0], [3000.0, 0.0], [0.0, 6000.0]], range_m=10_000.0, bitrate_bps=1e6
    )
    medium.radio(0).send(b"x", 10)
    assert medium.radio(1).take_arrived() == []  # nothing before the frame ends
    env.run()
    airtime = 80e-6
    (d1,) = medium.radio(1).take_arrived()
    (d2,) = medium.radio(2).take_arrived()
    assert d1.arrival_s == pytest.approx(airtime + 3000.0 / C_MPS, abs=1e-15)
    assert d2.arrival_s == pytest.approx(airtime + 6000.0 / C_MPS, abs=1e-15)
    # The frame's single event fires at the farthest receiver's arrival.
    assert env.now == d2.arrival_s


def test_ideal_channel_delivers_each_packet_once_to_neighbours_only(make_medium):
    positions = np.random.default_rng(7).uniform(0.0, 40.0, size=(30, 2))
    env, medium = make_medium(positions, range_m=10.0)
    frames_per_node = 3

    def talker(node):
        for k in range(frames_per_node):
            yield env.timeout(0.01 * (node + 1))
            medium.radio(node).send((node, k), 20)

    for node in range(medium.n_nodes):
        env.process(talker(node))
    env.run()

    degree_sum = 0
    for b in range(medium.n_nodes):
        got = [d.payload for d in medium.radio(b).take_arrived()]
        expected = [(a, k) for a in medium.neighbours(b).tolist() for k in range(frames_per_node)]
        assert got == expected  # sorted by (sender, sent_s), each exactly once
        degree_sum += len(medium.neighbours(b))
    n = medium.n_nodes
    counts = medium.counts()
    assert counts["transmissions"] == n * frames_per_node
    assert counts["receptions"] == degree_sum * frames_per_node
    assert counts["drops_range"] == (n * (n - 1) - degree_sum) * frames_per_node
    assert counts["drops_loss"] == 0
    assert all(type(v) in (int, float) for v in counts.values())
    assert 0 < degree_sum < n * (n - 1)  # the layout has both links and gaps


def test_take_arrived_sorts_by_sender_then_time_and_empties_inbox(make_medium):
    env, medium = make_medium([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]], range_m=5.0)

    def script():
        for sender, tag in [(2, "c1"), (0, "a1"), (2, "c2"), (1, "b1"), (0, "a2")]:
            medium.radio(sender).send(tag, 8)
            yield env.timeout(0.001)

    env.process(script())
    env.run()
    inbox = medium.radio(3)
    arrived = inbox.take_arrived()
    assert [d.payload for d in arrived] == ["a1", "a2", "b1", "c1", "c2"]
    assert [(d.sender, d.receiver) for d in arrived] == [(0, 3), (0, 3), (1, 3), (2, 3), (2, 3)]
    assert len(inbox.inbox) == 0
    assert inbox.take_arrived() == []


def test_payload_is_opaque_and_not_copied(make_medium):
    env, medium = make_medium([[0.0, 0.0], [1.0, 0.0]])
    payload = {"anything": [1, 2, 3]}
    medium.radio(0).send(payload, 12)
    env.run()
    (delivery,) = medium.radio(1).take_arrived()
    assert delivery.payload is payload


@pytest.mark.parametrize("size", [-1, 2.5])
def test_bad_size_rejected(make_medium, size):
    _, medium = make_medium([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises((ValueError, TypeError)):
        medium.radio(0).send("x", size)


def test_isolated_sender_schedules_nothing(make_medium):
    env, medium = make_medium([[0.0, 0.0], [100.0, 0.0]], range_m=10.0)
    medium.radio(0).send("x", 10)
    assert env.peek() == float("inf")
    assert medium.counts()["drops_range"] == 1

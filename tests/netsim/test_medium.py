"""The medium as a whole: the random-stream layout across levels, sends at one instant."""

import numpy as np
import pytest


def test_contention_level_streams_do_not_disturb_loss_draws(medium_for):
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


_IDEAL = {"range_m": 30}
_LOSSY = {"range_m": 30, "loss": {"model": "bernoulli", "p": 0.3}}


@pytest.mark.parametrize(
    ("config", "whole"),
    [(_IDEAL, False), (_IDEAL, True), (_LOSSY, False), (_LOSSY, True),
     ({"preset": "wifi-6mbps", "range_m": 30}, False), ({"preset": "802.15.4", "range_m": 30}, False)],
)  # fmt: skip
def test_sending_many_at_once_is_sending_each_in_turn(medium_for, config, whole):
    """`Medium.send_each` against each radio's `send` in the same order: the same
    deliveries (or whole broadcasts), arrivals and counters, instant after instant."""
    rng = np.random.default_rng(4)
    positions = rng.uniform(0, 60, size=(12, 2)).tolist()
    got = []
    for at_once in (False, True):
        env, medium = medium_for(config, positions, seed=5)
        take = medium.collect_broadcasts() if whole else None
        assert (take is not None) == whole

        def talk(medium=medium, env=env, at_once=at_once):
            for k in range(6):
                sends = [(n, (k, n), 20 + 7 * (n % 3)) for n in range(12) if (n + k) % 4]
                if at_once:
                    medium.send_each(sends)
                else:
                    for node, payload, size in sends:
                        medium.radio(node).send(payload, size)
                yield env.timeout(0.5)

        env.process(talk())
        env.run(until=3.5)
        if take is not None:
            seen = [(b.sender, b.payload, b.sent_s, b.receivers.tolist(), b.arrivals_s.tolist())
                    for b in take()]  # fmt: skip
        else:
            seen = [(d.sender, d.receiver, d.payload, d.sent_s, d.arrival_s)
                    for r in range(12) for d in medium.radio(r).take_arrived()]  # fmt: skip
        got.append((seen, medium.counts()))
    assert got[0] == got[1]
    assert got[0][0] and got[0][1]["receptions"] > 0


@pytest.mark.parametrize(("node", "error"), [(-1, ValueError), (12, ValueError), (1.5, TypeError)])
def test_sending_many_at_once_refuses_a_node_that_is_not_there(medium_for, node, error):
    """As `Medium.radio` does: nothing is sent from a node outside 0..n_nodes-1."""
    _, medium = medium_for(_IDEAL, np.zeros((12, 2)).tolist())
    with pytest.raises(error):
        medium.send_each([(0, "ok", 10), (node, "bad", 10)])
    assert medium.counts()["transmissions"] == 0

"""The medium as a whole: the random-stream layout across levels."""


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

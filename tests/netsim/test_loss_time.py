"""Gilbert-Elliott in time against the continuous-time chain's theory, and its keys.

With rates lam = 1 / mean_good_s and mu = 1 / mean_bad_s, the stationary bad
probability is pi_b = lam / (lam + mu) and, over a gap dt, P(bad | bad) = pi_b + pi_g
e^{-(lam + mu) dt}. Seeds are fixed, so these runs are deterministic; the bands are
the statistical justification that the fixed outcome is consistent with the model.
"""

import math

import numpy as np
import pytest

from netsim import ChannelConfigError, LossConfig, channel_config_from_mapping
from netsim.loss import LOSSES
from netsim.readers import unread_keys
from tests.netsim.test_loss import run_cluster

SIGMAS = 4.0


def time_loss(mean_good_s, mean_bad_s, loss_good=0.0, loss_bad=1.0):
    return LossConfig(
        model="gilbert_elliott_time",
        mean_good_s=mean_good_s,
        mean_bad_s=mean_bad_s,
        loss_good=loss_good,
        loss_bad=loss_bad,
    )


def decay(loss, dt_s):
    """e^{-(lam + mu) dt}: how much of the state at t0 is left at t0 + dt."""
    return math.exp(-(1.0 / loss.mean_good_s + 1.0 / loss.mean_bad_s) * dt_s)


def model_in_a_cluster(loss, n_nodes, seed):
    """The loss model as the medium builds it (child a of rng.spawn(n + 1) for sender
    a, the last child for the initial states), everyone in range of everyone."""
    rngs = np.random.default_rng(seed).spawn(n_nodes + 1)
    neighbours = [np.array([b for b in range(n_nodes) if b != a]) for a in range(n_nodes)]
    return LOSSES[loss.model](loss, rngs[:n_nodes], rngs[n_nodes], neighbours)


def lost_at(model, sender, times_s):
    """lost[k, j]: the frame sender sends at times_s[k] is lost at its j-th receiver."""
    kept = np.array([model.kept(sender, t) for t in times_s])
    return ~np.delete(kept, sender, axis=1)


def run_lengths(lost, value):
    """Lengths of the runs of `value` down each column, leaving out runs cut off by the
    end (censored); a run at the start has the same law (stationary start)."""
    flags = np.asarray(lost == value, dtype=np.int8)
    padded = np.vstack([np.zeros((1, flags.shape[1]), np.int8), flags])
    steps = np.diff(padded, axis=0).T  # per column: +1 where a run starts, -1 after it ends
    lengths = []
    for column in steps:
        starts, ends = np.flatnonzero(column == 1), np.flatnonzero(column == -1)
        lengths.append(ends - starts[: ends.size])
    return np.concatenate(lengths)


def sampled_mean_variance(loss, spacing_s):
    """Asymptotic n * Var(sample mean) of one link's loss indicator sampled every spacing_s.

    Sampled on a grid the chain is the per-frame one with lambda = e^{-(lam + mu)
    spacing}: Cov(L_0, L_k) = (loss_bad - loss_good)^2 pi_b pi_g lambda^k.
    """
    pi_b = loss.stationary_bad()
    lam = decay(loss, spacing_s)
    m = loss.mean_loss()
    spread = (loss.loss_bad - loss.loss_good) ** 2 * pi_b * (1 - pi_b)
    return m * (1 - m) + spread * 2 * lam / (1 - lam)


@pytest.mark.parametrize(
    ("mean_good_s", "mean_bad_s", "loss_good", "loss_bad"),
    [(0.016, 0.004, 0.0, 1.0), (0.009, 0.001, 0.0, 1.0), (0.02, 0.005, 0.02, 0.6)],
)
def test_time_loss_rate_matches_mean_loss(
    make_medium, mean_good_s, mean_bad_s, loss_good, loss_bad
):
    loss = time_loss(mean_good_s, mean_bad_s, loss_good, loss_bad)
    pi_b = mean_bad_s / (mean_good_s + mean_bad_s)
    expected = pi_b * loss_bad + (1 - pi_b) * loss_good
    assert loss.mean_loss() == pytest.approx(expected)
    # Through the medium: 4 nodes x 4000 frames, 1 ms apart, x 3 receivers = 48,000
    # link-packets on 12 independent links.
    _, lost = run_cluster(make_medium, 4, 4000, loss, seed=2)
    n = sum(v.size for v in lost.values())
    measured = sum(int(v.sum()) for v in lost.values()) / n
    band = SIGMAS * math.sqrt(sampled_mean_variance(loss, 1e-3) / n)
    assert abs(measured - expected) <= band, (measured, expected, band)


def test_time_loss_run_lengths_in_seconds_are_the_mean_periods():
    # 200 links of one sender, each looked at every 20 ms (mean_bad_s / 50) for 400 s.
    loss = time_loss(mean_good_s=4.0, mean_bad_s=1.0)
    spacing_s = 0.02
    lost = lost_at(model_in_a_cluster(loss, 201, seed=3), 0, spacing_s * np.arange(20_000))
    for value, mean_s, other_pi in ((True, 1.0, 0.8), (False, 4.0, 0.2)):
        runs = run_lengths(lost, value)
        # Sampled every spacing_s, a run is geometric: it ends at each sample with
        # q = pi_other (1 - e^{-(lam + mu) spacing}); its mean q^-1 spacing tends to
        # the mean period as spacing -> 0 (here 1.25 % above it).
        q = other_pi * (1.0 - decay(loss, spacing_s))
        expected_s = spacing_s / q
        band_s = SIGMAS * spacing_s * math.sqrt((1 - q) / q**2 / runs.size)
        measured_s = spacing_s * runs.mean()
        assert runs.size > 10_000
        assert abs(measured_s - expected_s) <= band_s, (value, measured_s, expected_s, band_s)
        assert measured_s == pytest.approx(mean_s, rel=0.05)


@pytest.mark.parametrize("dt_s", [0.0, 0.25, 0.75, 2.0])
def test_time_loss_after_a_loss_follows_the_transition_probability(dt_s):
    # P(lost at t + dt | lost at t) = pi_b + pi_g e^{-(lam + mu) dt} with loss 0 / 1.
    # 400 links, 100 pairs of frames (t, t + dt), the pairs 15 s (20 / (lam + mu))
    # apart so that they are independent.
    loss = time_loss(mean_good_s=3.0, mean_bad_s=1.0)
    pi_b = 0.25
    expected = pi_b + (1 - pi_b) * decay(loss, dt_s)
    starts = 15.0 * np.arange(100)
    times = np.column_stack([starts, starts + dt_s]).ravel()
    lost = lost_at(model_in_a_cluster(loss, 401, seed=4), 0, times)
    first, second = lost[0::2], lost[1::2]
    n = int(first.sum())
    measured = int((first & second).sum()) / n
    band = SIGMAS * math.sqrt(expected * (1 - expected) / n)
    assert abs(first.mean() - pi_b) <= SIGMAS * math.sqrt(pi_b * (1 - pi_b) / first.size)
    assert abs(measured - expected) <= band, (measured, expected, band)


def conditional_loss_after_silence(make_medium, loss, silence_s, n_nodes=50, seed=6):
    """Every node sends once at 0 and once after silence_s; return the second frames'
    outcomes and P(second lost | first lost) over the n (n - 1) links."""
    positions = np.random.default_rng(99).uniform(0.0, 1.0, size=(n_nodes, 2))
    env, medium = make_medium(positions, range_m=10.0, loss=loss, seed=seed)

    def talker(node):
        medium.radio(node).send((node, 0), 16)
        yield env.timeout(silence_s)
        medium.radio(node).send((node, 1), 16)

    for node in range(n_nodes):
        env.process(talker(node))
    env.run()
    received = np.zeros((2, n_nodes, n_nodes), dtype=bool)
    for b in range(n_nodes):
        for d in medium.radio(b).take_arrived():
            a, k = d.payload
            received[k, a, b] = True
    links = ~np.eye(n_nodes, dtype=bool)
    first, second = ~received[0][links], ~received[1][links]
    return second, int(first.sum()), int((first & second).sum()) / int(first.sum())


def test_time_loss_unused_link_changes_state_unlike_the_per_frame_chain(make_medium):
    # Both chains lose 1/6 of the packets in the long run. The per-frame chain steps
    # only when a frame crosses the link, so after any silence a link is where its
    # last packet left it: P(lost | previous lost) = 1 - p_bad_to_good, and 1000 s of
    # silence change nothing at all. The time chain forgets: after 1000 s
    # (e^{-120}) it is back to pi_b.
    per_frame = LossConfig(model="gilbert_elliott", p_good_to_bad=0.02, p_bad_to_good=0.1)
    in_time = time_loss(mean_good_s=50.0, mean_bad_s=10.0)
    assert per_frame.mean_loss() == pytest.approx(in_time.mean_loss())

    short, _, _ = conditional_loss_after_silence(make_medium, per_frame, 1e-3)
    long, n, measured = conditional_loss_after_silence(make_medium, per_frame, 1000.0)
    assert long.tolist() == short.tolist()
    expected = 1 - per_frame.p_bad_to_good
    assert n > 100
    assert abs(measured - expected) <= SIGMAS * math.sqrt(expected * (1 - expected) / n)

    _, n, measured = conditional_loss_after_silence(make_medium, in_time, 1000.0)
    expected = 1 / 6 + 5 / 6 * decay(in_time, 1000.0)
    assert n > 100
    assert abs(measured - expected) <= SIGMAS * math.sqrt(expected * (1 - expected) / n)


@pytest.mark.parametrize("level", [{}, {"reception": "unit_disk"}], ids=["default", "unit_disk"])
def test_time_draws_follow_the_documented_streams(make_medium, level):
    # Sender a draws two vectors of n uniforms per frame from child a of
    # rng.spawn(n + 1), loss first, state second; the initial states are one (n, n)
    # draw from the last child; the time is the frame's start. Replayed here link by
    # link from the closed form, at the default level and at a contention level
    # (senders 10 ms apart: no frame overlaps another).
    loss = time_loss(mean_good_s=0.5, mean_bad_s=0.3, loss_good=0.1, loss_bad=0.7)
    n, frames, spacing_s = 4, 60, 0.2
    env, medium = make_medium(np.zeros((n, 2)), range_m=10.0, loss=loss, seed=7, **level)

    def talker(node):
        yield env.timeout(0.01 * node)
        for k in range(frames):
            medium.radio(node).send((node, k), 8)
            yield env.timeout(spacing_s)

    for node in range(n):
        env.process(talker(node))
    env.run()
    children = np.random.default_rng(7).spawn(n + 1)
    pi_b = loss.stationary_bad()
    bad = children[n].random((n, n)) < pi_b
    times = np.zeros((n, n))
    received = {(d.payload, b) for b in range(n) for d in medium.radio(b).take_arrived()}
    for a in range(n):
        draws = children[a].random((frames, 2, n))
        t = 0.0 + 0.01 * a
        for k in range(frames):
            for b in range(n):
                left = decay(loss, t - times[a, b])
                p_bad = pi_b + (1 - pi_b) * left if bad[a, b] else pi_b * (1 - left)
                bad[a, b], times[a, b] = draws[k, 1, b] < p_bad, t
                if b != a:
                    lost = draws[k, 0, b] < (loss.loss_bad if bad[a, b] else loss.loss_good)
                    assert (((a, k), b) in received) == (not lost), (a, k, b)
            t += spacing_s  # as SimPy adds up the timeouts
    assert 0 < len(received) < n * (n - 1) * frames
    assert medium.counts()["drops_loss"] == n * (n - 1) * frames - len(received)


def test_time_mean_loss_and_burst_give_the_periods():
    loss = channel_config_from_mapping(
        {"loss": {"model": "gilbert_elliott_time", "mean_loss": 0.2, "mean_burst_s": 4}}
    ).loss
    assert (loss.mean_good_s, loss.mean_bad_s) == pytest.approx((16.0, 4.0))
    assert (loss.loss_good, loss.loss_bad) == (0.0, 1.0)
    assert loss.stationary_bad() == pytest.approx(0.2)
    assert loss.mean_loss() == pytest.approx(0.2)


def test_time_defaults_are_lossless_and_mean_loss_weighs_both_states():
    assert LossConfig(model="gilbert_elliott_time").mean_loss() == 0.0
    loss = time_loss(mean_good_s=3.0, mean_bad_s=1.0, loss_good=0.02, loss_bad=0.8)
    assert loss.mean_loss() == pytest.approx(0.25 * 0.8 + 0.75 * 0.02)


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("mean_good_s", 0.0, "(0.0, inf]"),
        ("mean_good_s", -1.0, "(0.0, inf]"),
        ("mean_good_s", math.nan, "(0.0, inf]"),
        ("mean_bad_s", 0.0, "(0.0, inf)"),
        ("mean_bad_s", -2.0, "(0.0, inf)"),
        ("mean_bad_s", math.inf, "(0.0, inf)"),
        ("mean_bad_s", "1", "real number"),
    ],
)
def test_time_durations_validated(field, value, allowed):
    with pytest.raises(ValueError) as error:
        LossConfig(model="gilbert_elliott_time", **{field: value})
    assert f"{field}={value!r}" in str(error.value) and allowed in str(error.value)
    with pytest.raises(ChannelConfigError) as error:
        channel_config_from_mapping({"loss": {"model": "gilbert_elliott_time", field: value}})
    assert str(error.value).startswith(f"channel.loss.{field}={value!r}")


@pytest.mark.parametrize(
    ("loss", "names"),
    [
        ({"mean_loss": 0.2}, ["channel.loss.mean_burst_s is missing"]),
        ({"mean_burst_s": 4}, ["channel.loss.mean_loss is missing"]),
        ({"mean_loss": 0.0, "mean_burst_s": 4}, ["mean_loss=0.0", "(0, 1)"]),
        ({"mean_loss": 1.0, "mean_burst_s": 4}, ["mean_loss=1.0", "(0, 1)"]),
        ({"mean_loss": -0.1, "mean_burst_s": 4}, ["mean_loss=-0.1", "(0, 1)"]),
        ({"mean_loss": "0.2", "mean_burst_s": 4}, ["mean_loss='0.2'", "number"]),
        ({"mean_loss": True, "mean_burst_s": 4}, ["mean_loss=True", "number"]),
        ({"mean_loss": 0.2, "mean_burst_s": 0}, ["mean_burst_s=0", "> 0 (seconds)"]),
        ({"mean_loss": 0.2, "mean_burst_s": -4}, ["mean_burst_s=-4", "> 0 (seconds)"]),
        ({"mean_loss": 0.2, "mean_burst_s": math.inf}, ["mean_burst_s=inf", "finite"]),
        (
            {"mean_loss": 0.2, "mean_burst_s": 4, "mean_bad_s": 3},
            ["channel.loss.mean_bad_s", "cannot be given with mean_loss and mean_burst_s"],
        ),
        (
            {"mean_loss": 0.2, "mean_burst_s": 4, "loss_bad": 0.5},
            ["channel.loss.loss_bad", "cannot be given"],
        ),
        (
            {"mean_loss": 0.2, "mean_burst": 4},
            ["channel.loss.mean_burst=4", "packets", "takes mean_burst_s (seconds)"],
        ),
    ],
)
def test_time_mean_loss_and_burst_errors_name_the_key(loss, names):
    with pytest.raises(ChannelConfigError) as error:
        channel_config_from_mapping({"loss": {"model": "gilbert_elliott_time", **loss}})
    for name in names:
        assert name in str(error.value)


@pytest.mark.parametrize(
    ("model", "names"),
    [
        ("gilbert_elliott", ["mean_burst_s=4", "needs model gilbert_elliott_time", "mean_burst"]),
        ("bernoulli", ["mean_burst_s=4", "needs model gilbert_elliott_time"]),
    ],
)
def test_burst_in_seconds_is_refused_by_the_other_models(model, names):
    with pytest.raises(ChannelConfigError) as error:
        channel_config_from_mapping({"loss": {"model": model, "mean_loss": 0.2, "mean_burst_s": 4}})
    for name in names:
        assert name in str(error.value)


@pytest.mark.parametrize(
    ("loss", "unread"),
    [
        (
            {"model": "gilbert_elliott_time", "mean_good_s": 5, "p_good_to_bad": 0.1},
            {"loss.p_good_to_bad": "loss.model gilbert_elliott"},
        ),
        (
            {"model": "gilbert_elliott_time", "p_bad_to_good": 0.1, "p": 0.2},
            {"loss.p_bad_to_good": "loss.model gilbert_elliott", "loss.p": "loss.model bernoulli"},
        ),
        (
            {"model": "gilbert_elliott", "p_good_to_bad": 0.1, "mean_bad_s": 2},
            {"loss.mean_bad_s": "loss.model gilbert_elliott_time"},
        ),
        (
            {"model": "bernoulli", "p": 0.1, "loss_bad": 0.5},
            {"loss.loss_bad": "loss.model gilbert_elliott or gilbert_elliott_time"},
        ),
        ({"model": "gilbert_elliott_time", "mean_good_s": 5, "mean_bad_s": 1, "loss_bad": 0.5}, {}),
        ({"model": "gilbert_elliott_time", "mean_loss": 0.2, "mean_burst_s": 4}, {}),
    ],
)
def test_keys_the_time_model_does_not_read_are_reported(loss, unread):
    assert unread_keys({"loss": loss}) == unread

"""Loss models against theory, and the common-random-numbers contract.

Seeds are fixed, so these runs are deterministic; the bands are the statistical
justification that the fixed outcome is consistent with the configured model.
"""

import math

import numpy as np
import pytest

from netsim import ChannelConfigError, LossConfig, channel_config_from_mapping
from netsim.loss import LOSSES

SIGMAS = 4.0


def run_cluster(make_medium, n_nodes, frames_per_node, loss, seed):
    """Every node in one 1 m square sends frames_per_node frames; return medium and
    lost[a][b] = boolean array over a's frames (True = not received by b)."""
    positions = np.random.default_rng(99).uniform(0.0, 1.0, size=(n_nodes, 2))
    env, medium = make_medium(positions, range_m=10.0, loss=loss, seed=seed)

    def talker(node):
        for k in range(frames_per_node):
            medium.radio(node).send((node, k), 16)
            yield env.timeout(1e-3)

    for node in range(n_nodes):
        env.process(talker(node))
    env.run()
    lost = {}
    for b in range(n_nodes):
        received = np.zeros((n_nodes, frames_per_node), dtype=bool)
        for d in medium.radio(b).take_arrived():
            a, k = d.payload
            assert not received[a, k], "duplicate delivery"
            received[a, k] = True
        for a in range(n_nodes):
            if a != b:
                lost[a, b] = ~received[a]
    return medium, lost


@pytest.mark.parametrize("p", [0.05, 0.3])
def test_bernoulli_loss_rate_within_binomial_band(make_medium, p):
    # 5 nodes x 1000 frames x 4 receivers = 20,000 link-packets.
    medium, lost = run_cluster(make_medium, 5, 1000, LossConfig(model="bernoulli", p=p), seed=1)
    n = sum(v.size for v in lost.values())
    measured = sum(int(v.sum()) for v in lost.values()) / n
    band = SIGMAS * math.sqrt(p * (1 - p) / n)
    assert n == 20_000
    assert abs(measured - p) <= band, (measured, p, band)
    counts = medium.counts()
    assert counts["drops_loss"] + counts["receptions"] == n
    assert counts["drops_loss"] == round(measured * n)


def markov_mean_variance(loss):
    """Asymptotic n * Var(sample mean) of the loss indicator on one GE link.

    Cov(L_0, L_k) = (loss_bad - loss_good)^2 pi_b pi_g lambda^k with
    lambda = 1 - p_gb - p_bg, so the variance is m(1 - m) plus twice the summed
    autocovariance.
    """
    pi_b = loss.stationary_bad()
    lam = 1.0 - loss.p_good_to_bad - loss.p_bad_to_good
    m = loss.mean_loss()
    spread = (loss.loss_bad - loss.loss_good) ** 2 * pi_b * (1 - pi_b)
    return m * (1 - m) + spread * 2 * lam / (1 - lam)


@pytest.mark.parametrize(
    ("p_gb", "p_bg", "loss_good", "loss_bad"),
    [(0.05, 0.25, 0.0, 1.0), (0.01, 0.1, 0.0, 1.0), (0.03, 0.2, 0.02, 0.6)],
)
def test_gilbert_elliott_loss_rate_matches_stationary(make_medium, p_gb, p_bg, loss_good, loss_bad):
    loss = LossConfig(
        model="gilbert_elliott",
        p_good_to_bad=p_gb,
        p_bad_to_good=p_bg,
        loss_good=loss_good,
        loss_bad=loss_bad,
    )
    # 4 nodes x 4000 frames x 3 receivers = 48,000 link-packets on 12 independent links.
    _, lost = run_cluster(make_medium, 4, 4000, loss, seed=2)
    n = sum(v.size for v in lost.values())
    measured = sum(int(v.sum()) for v in lost.values()) / n
    expected = loss.mean_loss()
    band = SIGMAS * math.sqrt(markov_mean_variance(loss) / n)
    assert abs(measured - expected) <= band, (measured, expected, band)


def burst_lengths(lost_sequence):
    """Lengths of runs of consecutive losses, leaving out a run cut off by the end
    (it is censored: its true length is unknown and biased short)."""
    lengths = []
    run = 0
    for is_lost in lost_sequence:
        if is_lost:
            run += 1
        elif run:
            lengths.append(run)
            run = 0
    return lengths


@pytest.mark.parametrize(("p_gb", "p_bg"), [(0.05, 0.25), (0.01, 0.1)])
def test_gilbert_elliott_mean_burst_length_is_one_over_p_bad_to_good(make_medium, p_gb, p_bg):
    loss = LossConfig(model="gilbert_elliott", p_good_to_bad=p_gb, p_bad_to_good=p_bg)
    _, lost = run_cluster(make_medium, 4, 4000, loss, seed=3)
    lengths = np.array([x for v in lost.values() for x in burst_lengths(v.tolist())])
    # With loss_bad = 1 and loss_good = 0 a burst is a sojourn in the bad state:
    # geometric with mean 1 / p_bg and variance (1 - p_bg) / p_bg^2. A burst at the
    # start of a link (stationary start) has the same law by memorylessness.
    expected = 1.0 / p_bg
    band = SIGMAS * math.sqrt((1 - p_bg) / p_bg**2 / lengths.size)
    assert lengths.size > 300
    assert abs(lengths.mean() - expected) <= band, (lengths.mean(), expected, band)


def loss_outcomes_of_node0(make_medium, loss, seed, extra_frames_from_node1):
    positions = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [50.0, 50.0]]
    env, medium = make_medium(positions, range_m=5.0, loss=loss, seed=seed)

    def script():
        for k in range(300):
            medium.radio(0).send(("n0", k), 10)
            yield env.timeout(1e-3)
            for j in range(extra_frames_from_node1 * (k % 3)):
                medium.radio(1).send(("n1", k, j), 10)
            yield env.timeout(1e-3)

    env.process(script())
    env.run()
    outcomes = {}
    for b in (1, 2, 3):
        for d in medium.radio(b).take_arrived():
            if d.payload[0] == "n0":
                outcomes[d.payload[1], b] = True
    return [[outcomes.get((k, b), False) for b in (1, 2, 3)] for k in range(300)]


@pytest.mark.parametrize(
    "loss",
    [
        LossConfig(model="bernoulli", p=0.3),
        LossConfig(model="gilbert_elliott", p_good_to_bad=0.1, p_bad_to_good=0.3),
        LossConfig(model="gilbert_elliott_time", mean_good_s=0.02, mean_bad_s=0.01),
    ],
    ids=["bernoulli", "gilbert_elliott", "gilbert_elliott_time"],
)
def test_common_random_numbers_extra_frames_elsewhere_do_not_change_outcomes(make_medium, loss):
    quiet = loss_outcomes_of_node0(make_medium, loss, seed=11, extra_frames_from_node1=0)
    busy = loss_outcomes_of_node0(make_medium, loss, seed=11, extra_frames_from_node1=2)
    other_seed = loss_outcomes_of_node0(make_medium, loss, seed=12, extra_frames_from_node1=0)
    flat = np.array(quiet)
    assert 0 < flat.sum() < flat.size  # both losses and receptions occurred
    assert busy == quiet
    assert other_seed != quiet


def test_bernoulli_draws_follow_the_documented_streams(make_medium):
    # Contract from netsim.medium's docstring: sender a uses child a of
    # rng.spawn(n + 1) and draws n uniforms per frame, indexed by receiver.
    p, n, frames = 0.4, 4, 50
    _, lost = run_cluster(make_medium, n, frames, LossConfig(model="bernoulli", p=p), seed=5)
    children = np.random.default_rng(5).spawn(n + 1)
    for a in range(n):
        draws = children[a].random((frames, n))
        for b in range(n):
            if b != a:
                assert lost[a, b].tolist() == (draws[:, b] < p).tolist()


def test_gilbert_elliott_decides_loss_before_stepping_the_state(make_medium):
    # p_gb = p_bg = 1 makes every link alternate states packet by packet, and
    # pi_b = 1/2. Loss-then-step means the first packet on a link is lost iff the
    # link's initial state (drawn from the last spawned child) is bad.
    loss = LossConfig(model="gilbert_elliott", p_good_to_bad=1.0, p_bad_to_good=1.0)
    n = 6
    _, lost = run_cluster(make_medium, n, 4, loss, seed=8)
    initial_bad = np.random.default_rng(8).spawn(n + 1)[n].random((n, n)) < 0.5
    for (a, b), sequence in lost.items():
        s0 = bool(initial_bad[a, b])
        assert sequence.tolist() == [s0, not s0, s0, not s0]


def test_out_of_range_links_do_not_advance_or_count_as_loss(make_medium):
    loss = LossConfig(model="bernoulli", p=0.5)
    env, medium = make_medium([[0.0, 0.0], [1.0, 0.0], [100.0, 0.0]], range_m=5.0, loss=loss)
    for _ in range(200):
        medium.radio(0).send("x", 1)
    env.run()
    counts = medium.counts()
    assert counts["drops_range"] == 200
    assert counts["drops_loss"] + counts["receptions"] == 200
    assert medium.radio(2).take_arrived() == []


def test_no_loss_draws_nothing_and_keeps_every_receiver():
    rngs = [np.random.default_rng(k) for k in range(3)]
    states = [r.bit_generator.state for r in rngs]
    neighbours = [np.array([1, 2]), np.array([0]), np.array([0])]
    model = LOSSES["none"](LossConfig(), rngs, np.random.default_rng(9), neighbours)
    assert model.surviving(0, neighbours[0], 0.0) is neighbours[0]
    assert model.kept(1, 0.5).all()
    ok, status = np.array([True, False, True]), np.zeros(3, dtype=np.int8)
    model.drop(model.kept(0, 1.0), ok, status)
    assert ok.tolist() == [True, False, True] and status.tolist() == [0, 0, 0]
    assert [r.bit_generator.state for r in rngs] == states


@pytest.mark.parametrize(
    "loss",
    [
        LossConfig(model="bernoulli", p=0.3),
        LossConfig(model="gilbert_elliott", p_good_to_bad=0.3, p_bad_to_good=0.4, loss_good=0.1),
        LossConfig(model="gilbert_elliott_time", mean_good_s=0.3, mean_bad_s=0.2, loss_good=0.1),
    ],
)
def test_surviving_is_kept_restricted_to_the_receivers(loss):
    # One draw sequence, two views: the default level asks for surviving
    # receivers, the contention levels for the kept mask over all nodes.
    n = 5
    neighbours = [np.array([b for b in range(n) if b != a]) for a in range(n)]

    def model():
        rngs = np.random.default_rng(4).spawn(n + 1)
        return LOSSES[loss.model](loss, rngs[:n], rngs[n], neighbours)

    by_mask, by_list = model(), model()
    for frame in range(50):
        a = frame % n
        kept = by_mask.kept(a, 0.1 * frame)
        survivors = by_list.surviving(a, neighbours[a], 0.1 * frame)
        assert survivors.tolist() == neighbours[a][kept[neighbours[a]]].tolist()


@pytest.mark.parametrize(("mean_loss", "mean_burst"), [(0.2, 4.0), (0.1, 2.0)])
def test_gilbert_elliott_from_mean_loss_and_burst_realises_both(make_medium, mean_loss, mean_burst):
    config = channel_config_from_mapping(
        {"loss": {"model": "gilbert_elliott", "mean_loss": mean_loss, "mean_burst": mean_burst}}
    )
    loss = config.loss
    assert (loss.loss_good, loss.loss_bad) == (0.0, 1.0)
    assert loss.mean_loss() == pytest.approx(mean_loss)
    _, lost = run_cluster(make_medium, 4, 4000, loss, seed=5)
    n = sum(v.size for v in lost.values())
    measured = sum(int(v.sum()) for v in lost.values()) / n
    band = SIGMAS * math.sqrt(markov_mean_variance(loss) / n)
    assert abs(measured - mean_loss) <= band, (measured, mean_loss, band)
    bursts = [length for v in lost.values() for length in burst_lengths(v)]
    assert np.mean(bursts) == pytest.approx(mean_burst, rel=0.1)


@pytest.mark.parametrize(
    ("loss", "names"),
    [
        ({"model": "gilbert_elliott", "mean_loss": 0.2}, ["mean_burst", "missing"]),
        ({"model": "bernoulli", "mean_loss": 0.2, "mean_burst": 3}, ["gilbert_elliott"]),
        (
            {"model": "gilbert_elliott", "mean_loss": 0.2, "mean_burst": 3, "loss_bad": 0.5},
            ["loss_bad", "cannot be given"],
        ),
        ({"model": "gilbert_elliott", "mean_loss": 1.0, "mean_burst": 3}, ["mean_loss=1.0"]),
        ({"model": "gilbert_elliott", "mean_loss": 0.2, "mean_burst": 0.5}, ["mean_burst=0.5"]),
        ({"model": "gilbert_elliott", "mean_loss": 0.9, "mean_burst": 1}, ["longer bursts"]),
    ],
)
def test_mean_loss_and_burst_errors_name_the_key(loss, names):
    with pytest.raises(ChannelConfigError) as error:
        channel_config_from_mapping({"loss": loss})
    for name in names:
        assert name in str(error.value)

"""The sinr level with an error-rate model: chunks, preamble detection, capture, draws.

Each expected value is computed here from the error-rate model and the frame layout
(header and payload bits, the SINR of each chunk), independently of the reception
code's bookkeeping.
"""

import math

import numpy as np
import pytest
import simpy

from netsim import Medium, channel_config_from_mapping
from netsim.error_rate import MODES, chunk_success
from netsim.phy import mean_rx_power_mw
from netsim.radio import COLLISION, HALF_DUPLEX
from netsim.topology import pairwise_distances

SIGMAS = 4.0
WIFI = {"preset": "wifi-6mbps", "mac": {"kind": "none"}}
NO_PD = {**WIFI, "phy": {"preamble_detection_dbm": None}}
# 100 bytes + 36 of header = 136 bytes: 1110 bits in 47 symbols at 6 Mb/s.
PAYLOAD_BITS = 47 * 24
HEADER_BITS = 24


def run(mapping, positions, sends, frames=1, gap_s=1e-3, seed=0, size=100):
    """Every (node, offset_s) sends one frame per period; return the medium and trace."""
    config = channel_config_from_mapping(mapping)
    env = simpy.Environment()
    medium = Medium(env, config, np.asarray(positions, float), np.random.default_rng(seed))

    def go(node, offset_s):
        yield env.timeout(offset_s)
        for k in range(frames):
            medium.radio(node).send((node, k), size)
            yield env.timeout(gap_s)

    for node, offset_s in sends:
        env.process(go(node, offset_s))
    env.run()
    return medium, config


def powers(config, positions):
    return mean_rx_power_mw(config.phy, pairwise_distances(np.asarray(positions, float)), None)


def snr_at(config, positions, a, b, interferers=()):
    power = powers(config, positions)
    noise = 10 ** (config.phy.noise_dbm() / 10)
    return power[a, b] / (noise + sum(power[i, b] for i in interferers))


def band(p, n):
    return SIGMAS * math.sqrt(max(p * (1 - p), 1e-4) / n)


@pytest.mark.parametrize(("model", "distance_m"), [("table", 130.0), ("nist", 105.0), ("yans", 139.0)])
def test_a_clean_link_delivers_the_product_of_header_and_payload(model, distance_m):
    mapping = {**NO_PD, "phy": {**NO_PD["phy"], "error_model": model}}
    positions = [[0.0, 0.0], [distance_m, 0.0]]
    medium, config = run(mapping, positions, [(0, 0.0)], frames=3000)
    snr = snr_at(config, positions, 0, 1)
    mode = MODES["ofdm-6mbps"]
    expected = float(
        chunk_success(model, mode, snr, HEADER_BITS) * chunk_success(model, mode, snr, PAYLOAD_BITS)
    )
    got = len(medium.radio(1).take_arrived()) / 3000
    assert 0.05 < expected < 0.95
    assert abs(got - expected) <= band(expected, 3000), (got, expected)


def test_equal_power_frames_in_the_same_instant_both_fail_preamble_detection():
    # R in the middle: A and B arrive at equal power and start together.
    positions = [[-10.0, 0.0], [0.0, 0.0], [10.0, 0.0]]
    medium, _ = run(WIFI, positions, [(0, 0.0), (2, 0.0)], frames=50)
    assert medium.radio(1).take_arrived() == []
    assert medium.counts()["drops_sinr"] >= 100


def test_without_preamble_detection_the_first_frame_survives_0_db_with_the_model_odds():
    # The receiver locks onto A (first in the instant); B overlaps all of it at equal
    # power, so A's whole frame is at SINR = S / (N + S): just under 0 dB.
    positions = [[-10.0, 0.0], [0.0, 0.0], [10.0, 0.0]]
    frames = 2000
    medium, config = run(NO_PD, positions, [(0, 0.0), (2, 0.0)], frames=frames)
    got = [d.sender for d in medium.radio(1).take_arrived()]
    snr = snr_at(config, positions, 0, 1, interferers=(2,))
    mode = MODES["ofdm-6mbps"]
    expected = float(
        chunk_success("table", mode, snr, HEADER_BITS)
        * chunk_success("table", mode, snr, PAYLOAD_BITS)
    )
    assert got.count(2) == 0
    assert abs(got.count(0) / frames - expected) <= band(expected, frames), expected


def test_a_stronger_frame_inside_the_detection_window_takes_the_receiver():
    # B is 6 dB stronger at R and starts 2 us after A: when A's window ends B is the
    # strongest contender, so A is dropped; B passes detection with A as interference.
    positions = [[-20.0, 0.0], [0.0, 0.0], [12.6, 0.0]]
    medium, _ = run(WIFI, positions, [(0, 0.0), (2, 2e-6)], frames=20)
    got = [d.sender for d in medium.radio(1).take_arrived()]
    assert got.count(2) == 20 and got.count(0) == 0


def test_after_the_window_the_first_frame_keeps_the_receiver_unless_capture_is_on():
    # B starts 10 us after A, 6 dB stronger: A is already locked. Without a capture
    # model B is only interference (A at about -6 dB fails, B is not received); with
    # SimpleFrameCaptureModel's 5 dB margin inside its 16 us window B takes over.
    positions = [[-20.0, 0.0], [0.0, 0.0], [12.6, 0.0]]
    sends = [(0, 0.0), (2, 10e-6)]
    medium, _ = run(WIFI, positions, sends, frames=20)
    assert medium.radio(1).take_arrived() == []
    capture = {**WIFI, "phy": {"capture_margin_db": 5.0}}
    medium, _ = run(capture, positions, sends, frames=20)
    got = [d.sender for d in medium.radio(1).take_arrived()]
    assert got.count(2) == 20 and got.count(0) == 0
    # Outside the window (20 us in) even capture leaves A locked.
    medium, _ = run(capture, positions, [(0, 0.0), (2, 20e-6)], frames=20)
    assert medium.radio(1).take_arrived() == []


def test_an_interferer_inside_the_payload_costs_only_its_own_chunk():
    # An interferer C (at R: SINR of A about -0.7 dB while it is on) covers part of
    # A's payload with a short frame; A's success is the clean part times the
    # interfered part, each at its own SINR (chunks of constant interference).
    positions = [[-20.0, 0.0], [0.0, 0.0], [19.0, 0.0]]
    frames = 2000
    # C sends 10 bytes (36 + 10 = 46 bytes: 68 us) starting 100 us into A's frame.
    config = channel_config_from_mapping(NO_PD)
    env = simpy.Environment()
    medium = Medium(env, config, np.asarray(positions, float), np.random.default_rng(4))

    def a():
        for k in range(frames):
            medium.radio(0).send(k, 100)
            yield env.timeout(1e-3)

    def c():
        yield env.timeout(100e-6)
        for k in range(frames):
            medium.radio(2).send(k, 10)
            yield env.timeout(1e-3)

    env.process(a())
    env.process(c())
    env.run()
    got = [d.sender for d in medium.radio(1).take_arrived()].count(0) / frames
    mode = MODES["ofdm-6mbps"]
    clean = snr_at(config, positions, 0, 1)
    hit = snr_at(config, positions, 0, 1, interferers=(2,))
    c_air = config.frame_airtime_s(46)
    hit_bits = math.floor(c_air * 6e6 + 1e-6)
    clean_bits = math.floor((100e-6 - 20e-6) * 6e6 + 1e-6) + math.floor(
        (208e-6 - 100e-6 - c_air) * 6e6 + 1e-6
    )
    expected = float(
        chunk_success("table", mode, clean, HEADER_BITS)
        * chunk_success("table", mode, clean, clean_bits)
        * chunk_success("table", mode, hit, hit_bits)
    )
    assert 0.05 < expected < 0.95, expected
    assert abs(got - expected) <= band(expected, frames), (got, expected)


def test_the_error_draws_are_fixed_per_sender_frame():
    # A pair far away adds frames (and draws) of its own: the first sender's outcomes
    # at its receiver do not change.
    positions = [[0.0, 0.0], [130.0, 0.0], [5000.0, 0.0], [5010.0, 0.0]]
    alone, _ = run(NO_PD, positions, [(0, 0.0)], frames=300, seed=9)
    busy, _ = run(NO_PD, positions, [(0, 0.0), (2, 0.0)], frames=300, seed=9)
    got_alone = [d.payload for d in alone.radio(1).take_arrived()]
    got_busy = [d.payload for d in busy.radio(1).take_arrived() if d.sender == 0]
    assert 0 < len(got_alone) < 300
    assert got_alone == got_busy


def test_lr_wpan_locks_above_minus_5_db_only():
    # Two senders at equal power start together: at arrival the second one sees the
    # first as interference (0 dB > -5 dB) but the receiver is already locked.
    cfg = channel_config_from_mapping({"preset": "802.15.4", "mac": {"kind": "none"}})
    assert cfg.phy.lock_sinr_db == -5.0 and cfg.phy.error_model == "oqpsk"
    positions = [[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]]
    medium, _ = run({"preset": "802.15.4", "mac": {"kind": "none"}}, positions,
                    [(0, 0.0), (2, 0.0)], frames=200, gap_s=0.02, size=50)  # fmt: skip
    got = [d.sender for d in medium.radio(1).take_arrived()]
    # O-QPSK at 0 dB keeps some of the first frames (ns-3: about 0.85 for 1016 bits).
    snr = snr_at(cfg, positions, 0, 1, interferers=(2,))
    frame_s = cfg.frame_airtime_s(61)
    expected = float(chunk_success("oqpsk", MODES["oqpsk-250kbps"], snr, math.ceil(frame_s * 250e3)))
    assert got.count(2) == 0
    assert abs(got.count(0) / 200 - expected) <= band(expected, 200), (got.count(0), expected)


# ns-3 3.37's LR-WPAN receiver (preset 802.15.4-ns3), frame by frame --------------------

WPAN_NS3 = {"preset": "802.15.4-ns3"}


def _wpan_reception(positions, phy=None, mac=None):
    from netsim.reception import Frame
    from netsim.reception_chunks import reception_class

    mapping = {**WPAN_NS3, "phy": phy or {}, "mac": mac or {}}
    config = channel_config_from_mapping(mapping)
    distances = pairwise_distances(np.asarray(positions, float))
    n = len(positions)
    reception = reception_class(config)(config, distances, np.random.default_rng(0).spawn(3 * n + 1))

    def frame(sender, start_s, size_bytes):
        f = Frame(sender, None, np.ones(n, dtype=bool))
        f.start_s = start_s
        f.end_s = start_s + config.frame_airtime_s(size_bytes + config.header_bytes)
        reception.start(f)
        return f

    return reception, frame


@pytest.mark.parametrize(("chunks", "received"), [("every_change", False), ("starts_and_end", True)])
def test_an_interferer_inside_a_frame_counts_only_where_every_change_closes_a_chunk(
    chunks, received
):
    # R at 0 is locked onto A (10 m, SNR 37 dB); B, 3 m from R and 15.7 dB stronger,
    # starts and ends inside A. Every change: the chunk under B is at -15.7 dB, where
    # O-QPSK is a coin toss per bit. ns-3's rule: that chunk closes at A's end, when B
    # is gone, so B does not count.
    reception, frame = _wpan_reception([[-10, 0], [0, 0], [3, 0]], phy={"chunks": chunks})
    a = frame(0, 0.0, 100)
    b = frame(2, 1e-3, 10)
    assert b.end_s < a.end_s
    reception.end(b)
    assert bool(reception.end(a)[1]) is received


@pytest.mark.parametrize("order", ["sender", "distance"])
def test_frames_starting_together_reach_a_receiver_nearest_sender_first(order):
    # A (10 m from R) starts first in the model's order, B (5 m, 9 dB stronger) in the
    # same instant; in ns-3 B arrives 17 ns earlier and R locks onto it.
    reception, frame = _wpan_reception([[-10, 0], [0, 0], [5, 0]], phy={"arrival_order": order})
    a = frame(0, 0.0, 50)
    b = frame(2, 0.0, 50)
    ok_a, ok_b = reception.end(a), reception.end(b)
    if order == "distance":
        assert ok_b[1] and not ok_a[1]
        assert a.status[1] == COLLISION
    else:
        # R locked onto A, at -9 dB SINR for all of it; B found R busy.
        assert not ok_a[1] and not ok_b[1]
        assert b.status[1] == COLLISION


@pytest.mark.parametrize(("gap_s", "deaf"), [(100e-6, True), (200e-6, False)])
def test_after_its_own_frame_a_radio_is_deaf_for_the_turnaround(gap_s, deaf):
    reception, frame = _wpan_reception([[0, 0], [10, 0]])
    a = frame(0, 0.0, 50)
    reception.end(a)
    b = frame(1, a.end_s + gap_s, 50)  # 192 us turnaround at node 0
    ok = reception.end(b)
    assert bool(ok[0]) is not deaf
    if deaf:
        assert b.status[0] == HALF_DUPLEX

"""Consensus rules: DESIGN.md, "Consensus (Choi, Brunet & How 2009, Table 1)".

Every expected outcome below is written by hand from the table in DESIGN.md, never
computed by the code under test.

Setting unless a case says otherwise: 4 agents, receiver i = 0, sender k = 1, third
agents m = 2 and n = 3, one task. In a row (k, m) / (i, m) / (none, m), m is z_ij; in a
row (m, *), m is z_kj (and n is z_ij). "Equal bids go to the lower agent index".
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edcbba.core.bundle import release_outbid
from edcbba.core.consensus import LEAVE, RESET, UPDATE, apply_message, decide
from edcbba.core.state import NO_WINNER, AgentState

NONE = NO_WINNER
N_A = 4
I, K, M, N = 0, 1, 2, 3


def stamps(**overrides: float) -> dict[int, float]:
    """Helper only for readability: stamps(a2=5) -> {2: 5.0}."""
    return {int(key[1:]): float(value) for key, value in overrides.items()}


def case(
    id_: str,
    *,
    zk: int,
    zi: int,
    yk: float,
    yi: float,
    expected: int,
    sk: dict[int, float] | None = None,
    si: dict[int, float] | None = None,
    i: int = I,
    k: int = K,
):
    """One table case. Stamps default to 1.0 for every agent on both sides."""
    s_i = np.ones(N_A)
    s_k = np.ones(N_A)
    for agent, value in (si or {}).items():
        s_i[agent] = value
    for agent, value in (sk or {}).items():
        s_k[agent] = value
    return pytest.param(i, k, zk, zi, yk, yi, s_k, s_i, expected, id=id_)


TABLE_CASES = [
    # ---- z_kj = k -------------------------------------------------------------
    case("k,i: y_kj>y_ij -> update", zk=K, zi=I, yk=5, yi=3, expected=UPDATE),
    case("k,i: y_kj<y_ij -> leave", zk=K, zi=I, yk=3, yi=5, expected=LEAVE),
    case(
        "k,i: y_kj<y_ij, all sender stamps newer -> leave (stamps irrelevant)",
        zk=K, zi=I, yk=3, yi=5, sk=stamps(a0=9, a1=9, a2=9, a3=9), expected=LEAVE,
    ),
    case("k,i: tie, k=1 > i=0 -> leave", zk=K, zi=I, yk=4, yi=4, expected=LEAVE),
    case(
        "k,i: tie, sender k=1 < receiver i=2 -> update",
        i=2, k=1, zk=1, zi=2, yk=4, yi=4, expected=UPDATE,
    ),
    case("k,k: update (sender bid lower)", zk=K, zi=K, yk=2, yi=5, expected=UPDATE),
    case(
        "k,k: update (sender stamps older)",
        zk=K, zi=K, yk=2, yi=5, sk=stamps(a1=0, a2=0, a3=0), expected=UPDATE,
    ),
    case(
        "k,m: s_km>s_im -> update (sender bid lower)",
        zk=K, zi=M, yk=2, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case("k,m: y_kj>y_ij -> update (stamps equal)", zk=K, zi=M, yk=5, yi=2, expected=UPDATE),
    case(
        "k,m: y_kj>y_ij, s_km<s_im -> update",
        zk=K, zi=M, yk=5, yi=2, sk=stamps(a2=1), si=stamps(a2=3), expected=UPDATE,
    ),
    case("k,m: neither (stamps equal, bid lower) -> leave", zk=K, zi=M, yk=2, yi=5, expected=LEAVE),
    case(
        "k,m: neither (s_km<s_im, bid lower) -> leave",
        zk=K, zi=M, yk=2, yi=5, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "k,m: only s_kn newer for n!=m (m=z_ij) -> leave",
        zk=K, zi=M, yk=2, yi=5, sk=stamps(a3=9), expected=LEAVE,
    ),
    case("k,m: tie, k=1 < m=2 -> update", zk=K, zi=M, yk=4, yi=4, expected=UPDATE),
    case(
        "k,m: tie, k=2 > m=1 -> leave",
        i=0, k=2, zk=2, zi=1, yk=4, yi=4, expected=LEAVE,
    ),
    case("k,none: update", zk=K, zi=NONE, yk=2, yi=0, expected=UPDATE),
    case(
        "k,none: update (sender stamps older)",
        zk=K, zi=NONE, yk=2, yi=0, sk=stamps(a0=0, a1=0, a2=0, a3=0), expected=UPDATE,
    ),
    # ---- z_kj = i -------------------------------------------------------------
    case("i,i: leave (sender bid higher)", zk=I, zi=I, yk=9, yi=3, expected=LEAVE),
    case(
        "i,i: leave (sender stamps newer)",
        zk=I, zi=I, yk=9, yi=3, sk=stamps(a0=9, a1=9, a2=9, a3=9), expected=LEAVE,
    ),
    case("i,k: reset", zk=I, zi=K, yk=3, yi=5, expected=RESET),
    case("i,k: reset (sender bid higher)", zk=I, zi=K, yk=7, yi=5, expected=RESET),
    case(
        "i,m: s_km>s_im -> reset",
        zk=I, zi=M, yk=3, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=RESET,
    ),
    case("i,m: s_km==s_im -> leave", zk=I, zi=M, yk=3, yi=5, expected=LEAVE),
    case(
        "i,m: s_km<s_im -> leave",
        zk=I, zi=M, yk=3, yi=5, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case("i,m: s_km==s_im, y_kj>y_ij -> leave (bid irrelevant)", zk=I, zi=M, yk=7, yi=5, expected=LEAVE),
    case(
        "i,m: only s_kn newer for n!=m -> leave",
        zk=I, zi=M, yk=3, yi=5, sk=stamps(a3=9), expected=LEAVE,
    ),
    case("i,none: leave", zk=I, zi=NONE, yk=3, yi=0, expected=LEAVE),
    case(
        "i,none: leave (sender stamps newer)",
        zk=I, zi=NONE, yk=3, yi=0, sk=stamps(a0=9, a1=9, a2=9, a3=9), expected=LEAVE,
    ),
    # ---- z_kj = m (m is the agent the sender names) ---------------------------
    case(
        "m,i: s_km>s_im and y_kj>y_ij -> update",
        zk=M, zi=I, yk=5, yi=3, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case(
        "m,i: s_km>s_im, y_kj<y_ij -> leave",
        zk=M, zi=I, yk=3, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=LEAVE,
    ),
    case("m,i: y_kj>y_ij, s_km==s_im -> leave", zk=M, zi=I, yk=5, yi=3, expected=LEAVE),
    case(
        "m,i: y_kj>y_ij, s_km<s_im -> leave",
        zk=M, zi=I, yk=5, yi=3, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "m,i: neither -> leave",
        zk=M, zi=I, yk=3, yi=5, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "m,i: y_kj>y_ij, only s_ki newer (m=z_kj, not i) -> leave",
        zk=M, zi=I, yk=5, yi=3, sk=stamps(a0=9), expected=LEAVE,
    ),
    case(
        "m,i: s_km>s_im, tie, m=2 > i=0 -> leave",
        zk=M, zi=I, yk=4, yi=4, sk=stamps(a2=5), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "m,i: s_km>s_im, tie, m=2 < i=3 -> update",
        i=3, k=1, zk=2, zi=3, yk=4, yi=4, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case(
        "m,k: s_km>s_im -> update",
        zk=M, zi=K, yk=5, yi=3, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case(
        "m,k: s_km>s_im -> update (sender bid lower)",
        zk=M, zi=K, yk=3, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case("m,k: s_km==s_im -> reset", zk=M, zi=K, yk=5, yi=3, expected=RESET),
    case(
        "m,k: s_km<s_im -> reset",
        zk=M, zi=K, yk=5, yi=3, sk=stamps(a2=1), si=stamps(a2=3), expected=RESET,
    ),
    case(
        "m,k: only s_kk newer (m=z_kj, not k) -> reset",
        zk=M, zi=K, yk=5, yi=3, sk=stamps(a1=9), expected=RESET,
    ),
    case(
        "m,m: s_km>s_im -> update (sender bid lower)",
        zk=M, zi=M, yk=3, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case("m,m: s_km==s_im -> leave (sender bid higher)", zk=M, zi=M, yk=5, yi=3, expected=LEAVE),
    case(
        "m,m: s_km<s_im -> leave",
        zk=M, zi=M, yk=5, yi=3, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "m,n: rule1 s_km>s_im and s_kn>s_in -> update (sender bid lower)",
        zk=M, zi=N, yk=3, yi=5, sk=stamps(a2=5, a3=5), si=stamps(a2=3, a3=3), expected=UPDATE,
    ),
    case(
        "m,n: rule2 s_km>s_im and y_kj>y_ij -> update (s_kn==s_in)",
        zk=M, zi=N, yk=5, yi=3, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case(
        "m,n: rule2 s_km>s_im and y_kj>y_ij -> update (s_kn<s_in)",
        zk=M, zi=N, yk=5, yi=3, sk=stamps(a2=5, a3=1), si=stamps(a2=3, a3=3), expected=UPDATE,
    ),
    case(
        "m,n: rule2 tie, m=2 < n=3 -> update",
        zk=M, zi=N, yk=4, yi=4, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case(
        "m,n: rule2 tie, m=3 > n=2 -> leave",
        zk=3, zi=2, yk=4, yi=4, sk=stamps(a3=5), si=stamps(a3=3), expected=LEAVE,
    ),
    case(
        "m,n: rule3 s_kn>s_in and s_im>s_km -> reset",
        zk=M, zi=N, yk=3, yi=5, sk=stamps(a2=1, a3=5), si=stamps(a2=3, a3=3), expected=RESET,
    ),
    case(
        "m,n: rule3 -> reset (sender bid higher)",
        zk=M, zi=N, yk=7, yi=5, sk=stamps(a2=1, a3=5), si=stamps(a2=3, a3=3), expected=RESET,
    ),
    case(
        "m,n: leave, s_km>s_im only, bid lower",
        zk=M, zi=N, yk=3, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "m,n: leave, s_kn>s_in but s_km==s_im (rule3 needs s_im>s_km)",
        zk=M, zi=N, yk=7, yi=5, sk=stamps(a3=5), si=stamps(a3=3), expected=LEAVE,
    ),
    case(
        "m,n: leave, s_im>s_km but s_kn==s_in",
        zk=M, zi=N, yk=7, yi=5, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case("m,n: leave, all stamps equal, bid higher", zk=M, zi=N, yk=7, yi=5, expected=LEAVE),
    case(
        "m,n: leave, s_km<s_im and s_kn<s_in",
        zk=M, zi=N, yk=7, yi=5, sk=stamps(a2=1, a3=1), si=stamps(a2=3, a3=3), expected=LEAVE,
    ),
    case(
        "m,none: s_km>s_im -> update",
        zk=M, zi=NONE, yk=3, yi=0, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case("m,none: s_km==s_im -> leave", zk=M, zi=NONE, yk=3, yi=0, expected=LEAVE),
    case(
        "m,none: s_km<s_im -> leave",
        zk=M, zi=NONE, yk=3, yi=0, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    # ---- z_kj = none ----------------------------------------------------------
    case("none,i: leave", zk=NONE, zi=I, yk=0, yi=5, expected=LEAVE),
    case(
        "none,i: leave (sender stamps newer)",
        zk=NONE, zi=I, yk=0, yi=5, sk=stamps(a0=9, a1=9, a2=9, a3=9), expected=LEAVE,
    ),
    case("none,k: update", zk=NONE, zi=K, yk=0, yi=5, expected=UPDATE),
    case(
        "none,k: update (sender stamps older)",
        zk=NONE, zi=K, yk=0, yi=5, sk=stamps(a0=0, a1=0, a2=0, a3=0), expected=UPDATE,
    ),
    case(
        "none,m: s_km>s_im -> update",
        zk=NONE, zi=M, yk=0, yi=5, sk=stamps(a2=5), si=stamps(a2=3), expected=UPDATE,
    ),
    case("none,m: s_km==s_im -> leave", zk=NONE, zi=M, yk=0, yi=5, expected=LEAVE),
    case(
        "none,m: s_km<s_im -> leave",
        zk=NONE, zi=M, yk=0, yi=5, sk=stamps(a2=1), si=stamps(a2=3), expected=LEAVE,
    ),
    case(
        "none,m: only s_kn newer for n!=m -> leave",
        zk=NONE, zi=M, yk=0, yi=5, sk=stamps(a3=9), expected=LEAVE,
    ),
    case("none,none: leave", zk=NONE, zi=NONE, yk=0, yi=0, expected=LEAVE),
    case(
        "none,none: leave (sender stamps newer)",
        zk=NONE, zi=NONE, yk=0, yi=0, sk=stamps(a0=9, a1=9, a2=9, a3=9), expected=LEAVE,
    ),
]


@pytest.mark.parametrize("i, k, zk, zi, yk, yi, s_k, s_i, expected", TABLE_CASES)
def test_table_row(i, k, zk, zi, yk, yi, s_k, s_i, expected):
    actions = decide(
        i, k,
        np.array([yi], dtype=float), np.array([zi], dtype=np.int64), s_i.copy(),
        np.array([yk], dtype=float), np.array([zk], dtype=np.int64), s_k.copy(),
    )
    assert actions.dtype == np.int8
    assert actions.shape == (1,)
    assert int(actions[0]) == expected


# ---------------------------------------------------------------------------------
# 2. Several tasks, several rows, one call.
# ---------------------------------------------------------------------------------

# One stamp vector for all tasks: in the message agent 2 is newer (5 > 3), agent 3 is
# older (1 < 2); agents 0 and 1 equal.
VEC_S_I = np.array([1.0, 1.0, 3.0, 2.0])
VEC_S_K = np.array([1.0, 1.0, 5.0, 1.0])
# (z_kj, z_ij, y_kj, y_ij, expected)  -- expected by hand from the table
VEC_TASKS = [
    (K, I, 5.0, 3.0, UPDATE),     # k,i higher
    (K, I, 3.0, 5.0, LEAVE),      # k,i lower
    (K, K, 2.0, 5.0, UPDATE),     # k,k
    (K, 2, 2.0, 5.0, UPDATE),     # k,m with s_km newer (m=2)
    (K, 3, 2.0, 5.0, LEAVE),      # k,m with s_km older (m=3), bid lower
    (K, NONE, 2.0, 0.0, UPDATE),  # k,none
    (I, I, 9.0, 3.0, LEAVE),      # i,i
    (I, K, 3.0, 5.0, RESET),      # i,k
    (I, 2, 3.0, 5.0, RESET),      # i,m newer
    (I, 3, 3.0, 5.0, LEAVE),      # i,m older
    (I, NONE, 3.0, 0.0, LEAVE),   # i,none
    (2, I, 5.0, 3.0, UPDATE),     # m,i newer and higher
    (3, I, 5.0, 3.0, LEAVE),      # m,i older
    (2, K, 3.0, 5.0, UPDATE),     # m,k newer
    (3, K, 3.0, 5.0, RESET),      # m,k older
    (2, 2, 3.0, 5.0, UPDATE),     # m,m newer
    (3, 3, 5.0, 3.0, LEAVE),      # m,m older
    (2, 3, 3.0, 5.0, LEAVE),      # m,n: m newer, n older, bid lower -> no rule
    (2, 3, 5.0, 3.0, UPDATE),     # m,n: rule 2
    (3, 2, 3.0, 5.0, RESET),      # m,n: rule 3 (n=2 newer, s_im > s_km for m=3)
    (2, NONE, 3.0, 0.0, UPDATE),  # m,none newer
    (3, NONE, 3.0, 0.0, LEAVE),   # m,none older
    (NONE, I, 0.0, 5.0, LEAVE),   # none,i
    (NONE, K, 0.0, 5.0, UPDATE),  # none,k
    (NONE, 2, 0.0, 5.0, UPDATE),  # none,m newer
    (NONE, 3, 0.0, 5.0, LEAVE),   # none,m older
    (NONE, NONE, 0.0, 0.0, LEAVE),  # none,none
]


def test_vectorised_many_rows_one_call():
    zk = np.array([t[0] for t in VEC_TASKS], dtype=np.int64)
    zi = np.array([t[1] for t in VEC_TASKS], dtype=np.int64)
    yk = np.array([t[2] for t in VEC_TASKS])
    yi = np.array([t[3] for t in VEC_TASKS])
    expected = np.array([t[4] for t in VEC_TASKS], dtype=np.int8)
    actions = decide(I, K, yi, zi, VEC_S_I.copy(), yk, zk, VEC_S_K.copy())
    assert actions.dtype == np.int8
    assert actions.shape == (len(VEC_TASKS),)
    np.testing.assert_array_equal(actions, expected)
    # Same answer task by task.
    for j in range(len(VEC_TASKS)):
        one = decide(I, K, yi[j:j + 1], zi[j:j + 1], VEC_S_I.copy(),
                     yk[j:j + 1], zk[j:j + 1], VEC_S_K.copy())
        assert int(one[0]) == expected[j], j


# ---------------------------------------------------------------------------------
# 3. apply_message: table first, timestamps after.
# ---------------------------------------------------------------------------------


def make_state(index=I, y=(), z=(), s=None, bundle=(), path=()):
    st_ = AgentState.initial(index, N_A, len(y))
    st_.winning_bids[:] = y
    st_.winners[:] = z
    if s is not None:
        st_.timestamps[:] = s
    st_.bundle = list(bundle)
    st_.path = list(path)
    return st_


def test_apply_timestamps_after_table_row_k_m_update():
    # Row (k, m), m = 2: sender's bid is lower, but s_km = 5 > s_im = 3 -> update.
    # Had s_i been merged first, s_im would be 5 and the row would leave.
    state = make_state(y=[5.0], z=[M], s=[0.0, 1.0, 3.0, 1.0])
    changed = apply_message(
        state, K, np.array([2.0]), np.array([K]), np.array([0.0, 1.0, 5.0, 1.0]), 10.0
    )
    assert changed
    assert state.winners[0] == K
    assert state.winning_bids[0] == 2.0
    assert state.timestamps[M] == 5.0


def test_apply_timestamps_after_table_row_i_m_reset():
    # Row (i, m), m = 2, s_km > s_im -> reset (leave if stamps were merged first).
    state = make_state(y=[5.0], z=[M], s=[0.0, 1.0, 3.0, 1.0])
    apply_message(
        state, K, np.array([3.0]), np.array([I]), np.array([0.0, 1.0, 5.0, 1.0]), 10.0
    )
    assert state.winners[0] == NO_WINNER
    assert state.winning_bids[0] == 0.0


def test_apply_timestamps_after_table_row_m_k_update():
    # Row (m, k), m = 2, s_km > s_im -> update (reset if stamps were merged first).
    state = make_state(y=[5.0], z=[K], s=[0.0, 1.0, 3.0, 1.0])
    apply_message(
        state, K, np.array([4.0]), np.array([M]), np.array([0.0, 1.0, 5.0, 1.0]), 10.0
    )
    assert state.winners[0] == M
    assert state.winning_bids[0] == 4.0


def test_apply_timestamp_rules():
    # s_i = [own 2, s_ik 4, s_i2 3, s_i3 8];  s_k = [s_ki 9, s_kk 50, s_k2 6, s_k3 1]
    state = make_state(y=[0.0], z=[NONE], s=[2.0, 4.0, 3.0, 8.0])
    stamps_k = np.array([9.0, 50.0, 6.0, 1.0])
    apply_message(state, K, np.array([0.0]), np.array([NONE]), stamps_k, 7.5)
    assert state.timestamps[I] == 2.0   # receiver's own entry: not the sender's view (9)
    assert state.timestamps[K] == 7.5   # s_ik = time of reception (not s_kk = 50, not max)
    assert state.timestamps[2] == 6.0   # max(3, 6)
    assert state.timestamps[3] == 8.0   # max(8, 1)
    # The message itself is not modified.
    np.testing.assert_array_equal(stamps_k, [9.0, 50.0, 6.0, 1.0])


def test_apply_s_ik_is_reception_time_even_if_older_value_was_larger():
    # DESIGN: "s_ik = time of reception" (an assignment, not a max).
    state = make_state(y=[0.0], z=[NONE], s=[0.0, 20.0, 0.0, 0.0])
    apply_message(state, K, np.array([0.0]), np.array([NONE]), np.zeros(N_A), 12.0)
    assert state.timestamps[K] == 12.0


def test_apply_returns_changed_flag():
    # Nothing changes: row (i, i) leaves.
    state = make_state(y=[5.0], z=[I], s=[0.0, 0.0, 0.0, 0.0], bundle=[0], path=[0])
    changed = apply_message(state, K, np.array([7.0]), np.array([I]), np.zeros(N_A), 1.0)
    assert not changed
    assert state.winners[0] == I and state.winning_bids[0] == 5.0
    assert state.bundle == [0]
    # Row (k, i) with a higher sender bid changes the winner.
    changed = apply_message(state, K, np.array([7.0]), np.array([K]), np.zeros(N_A), 2.0)
    assert changed


# ---------------------------------------------------------------------------------
# 4. Release of outbid tasks.
# ---------------------------------------------------------------------------------


def test_apply_message_releases_outbid_task_and_later_ones():
    # Tasks: a = 2, b = 0, c = 3 held by i (bundle order a, b, c); task 1 held by m.
    a, b, c = 2, 0, 3
    state = make_state(
        y=[4.0, 2.0, 6.0, 3.0], z=[I, M, I, I], s=[0.0, 1.0, 1.0, 1.0], bundle=[a, b, c], path=[c, a, b]
    )
    # Message: sender claims b with a higher bid (row (k, i) -> update); for a and c it
    # agrees that i holds them (row (i, i) -> leave); task 1 it agrees on (row (m, m),
    # equal stamps -> leave).
    bids_k = np.array([9.0, 2.0, 6.0, 3.0])
    winners_k = np.array([K, M, I, I])
    changed = apply_message(state, K, bids_k, winners_k, np.array([0.0, 1.0, 1.0, 1.0]), 5.0)
    assert changed
    assert state.bundle == [a]
    assert state.path == [a]
    assert state.winners[b] == K and state.winning_bids[b] == 9.0
    assert state.winners[c] == NO_WINNER and state.winning_bids[c] == 0.0
    assert state.winners[a] == I and state.winning_bids[a] == 6.0
    assert state.winners[1] == M and state.winning_bids[1] == 2.0


def test_release_outbid_leaves_later_task_naming_someone_else():
    # bundle a=0, b=1, c=2, d=3: b lost to m, c already names n (must stay), d still i.
    state = make_state(
        y=[5.0, 7.0, 8.0, 3.0], z=[I, M, N, I], bundle=[0, 1, 2, 3], path=[3, 1, 0, 2]
    )
    released = release_outbid(state)
    assert released
    assert state.bundle == [0]
    assert state.path == [0]
    np.testing.assert_array_equal(state.winners, [I, M, N, NO_WINNER])
    np.testing.assert_array_equal(state.winning_bids, [5.0, 7.0, 8.0, 0.0])


def test_release_outbid_first_task_lost_empties_bundle():
    state = make_state(y=[5.0, 7.0, 8.0], z=[K, I, I], bundle=[0, 2, 1], path=[1, 2, 0])
    assert release_outbid(state)
    assert state.bundle == [] and state.path == []
    np.testing.assert_array_equal(state.winners, [K, NO_WINNER, NO_WINNER])
    np.testing.assert_array_equal(state.winning_bids, [5.0, 0.0, 0.0])


def test_release_outbid_reset_winner_counts_as_lost():
    # A task reset to "none" by the table is no longer won by i either.
    state = make_state(y=[5.0, 0.0, 8.0], z=[I, NONE, I], bundle=[0, 1, 2], path=[2, 0, 1])
    assert release_outbid(state)
    assert state.bundle == [0] and state.path == [0]
    np.testing.assert_array_equal(state.winners, [I, NONE, NONE])
    np.testing.assert_array_equal(state.winning_bids, [5.0, 0.0, 0.0])


def test_release_outbid_nothing_lost():
    state = make_state(y=[5.0, 7.0, 1.0], z=[I, I, M], bundle=[1, 0], path=[0, 1])
    assert not release_outbid(state)
    assert state.bundle == [1, 0] and state.path == [0, 1]
    np.testing.assert_array_equal(state.winners, [I, I, M])
    np.testing.assert_array_equal(state.winning_bids, [5.0, 7.0, 1.0])


# ---------------------------------------------------------------------------------
# 5. Property tests.
# ---------------------------------------------------------------------------------


def reference_action(i, k, yi, zi, si, yk, zk, sk):
    """Scalar transcription of DESIGN.md's table, written independently for the tests."""

    def newer(a):  # s_ka > s_ia
        return sk[a] > si[a]

    def outbid():  # y_kj > y_ij, equal bids to the lower agent index
        return yk > yi or (yk == yi and zk < zi)

    def kind(z):
        if z == NONE:
            return "none"
        if z == i:
            return "i"
        if z == k:
            return "k"
        return "m"

    a, b = kind(zk), kind(zi)
    if a == "k":
        if b == "i":
            return UPDATE if outbid() else LEAVE
        if b in ("k", "none"):
            return UPDATE
        return UPDATE if (newer(zi) or outbid()) else LEAVE
    if a == "i":
        if b == "k":
            return RESET
        if b == "m":
            return RESET if newer(zi) else LEAVE
        return LEAVE
    if a == "m":
        m = zk
        if b == "i":
            return UPDATE if (newer(m) and outbid()) else LEAVE
        if b == "k":
            return UPDATE if newer(m) else RESET
        if b == "none":
            return UPDATE if newer(m) else LEAVE
        if zi == m:
            return UPDATE if newer(m) else LEAVE
        n = zi
        if newer(m) and newer(n):
            return UPDATE
        if newer(m) and outbid():
            return UPDATE
        if newer(n) and si[m] > sk[m]:
            return RESET
        return LEAVE
    # a == "none"
    if b == "k":
        return UPDATE
    if b == "m":
        return UPDATE if newer(zi) else LEAVE
    return LEAVE


N_T = 6
agents = st.integers(min_value=0, max_value=N_A - 1)
winner = st.integers(min_value=-1, max_value=N_A - 1)
# Few distinct values so that ties in bids and stamps are common.
bid = st.sampled_from([1.0, 2.0, 3.0])
stamp = st.sampled_from([0.0, 1.0, 2.0])


@st.composite
def views(draw):
    z = np.array(draw(st.lists(winner, min_size=N_T, max_size=N_T)), dtype=np.int64)
    y = np.array([draw(bid) if zj != NONE else 0.0 for zj in z])
    s = np.array(draw(st.lists(stamp, min_size=N_A, max_size=N_A)))
    return y, z, s


@st.composite
def pairs(draw):
    i = draw(agents)
    k = draw(agents.filter(lambda a: a != i))
    return i, k


@settings(max_examples=400, deadline=None)
@given(pair=pairs(), view_i=views(), view_k=views())
def test_property_decide_matches_table(pair, view_i, view_k):
    i, k = pair
    (yi, zi, si), (yk, zk, sk) = view_i, view_k
    inputs = [a.copy() for a in (yi, zi, si, yk, zk, sk)]
    actions = decide(i, k, yi, zi, si, yk, zk, sk)
    assert actions.dtype == np.int8 and actions.shape == (N_T,)
    assert set(actions.tolist()) <= {LEAVE, UPDATE, RESET}
    expected = [
        reference_action(i, k, yi[j], zi[j], si, yk[j], zk[j], sk) for j in range(N_T)
    ]
    assert actions.tolist() == expected
    # decide does not modify its inputs.
    for before, after in zip(inputs, (yi, zi, si, yk, zk, sk)):
        np.testing.assert_array_equal(before, after)


@settings(max_examples=200, deadline=None)
@given(pair=pairs(), view=views())
def test_property_identical_view_without_i_or_k_leaves(pair, view):
    # Same (y, z, s) on both sides and no task names i or k: only rows (m, m) with
    # s_km == s_im and (none, none) occur, both of which leave.
    i, k = pair
    y, z, s = view
    others = [a for a in range(N_A) if a not in (i, k)]
    z = np.array([others[abs(int(v)) % len(others)] if v != NONE else NONE for v in z])
    y = np.where(z == NONE, 0.0, y)
    actions = decide(i, k, y.copy(), z.copy(), s.copy(), y.copy(), z.copy(), s.copy())
    assert actions.tolist() == [LEAVE] * N_T


@settings(max_examples=200, deadline=None)
@given(pair=pairs(), view=views(), received=st.sampled_from([3.0, 4.0]))
def test_property_identical_view_is_a_fixed_point(pair, view, received):
    # Same (y, z, s) on both sides, any winners: rows (k,k) update to the same value,
    # (i,i), (m,m) with equal stamps and (none,none) leave; so y and z do not change.
    i, k = pair
    y, z, s = view
    state = make_state(index=i, y=y, z=z, s=s)
    changed = apply_message(state, k, y.copy(), z.copy(), s.copy(), received)
    assert not changed
    np.testing.assert_array_equal(state.winning_bids, y)
    np.testing.assert_array_equal(state.winners, z)


@settings(max_examples=200, deadline=None)
@given(pair=pairs(), view_i=views(), view_k=views(), received=st.sampled_from([0.5, 5.0]))
def test_property_apply_message_matches_table_then_stamps(pair, view_i, view_k, received):
    # Bundle empty, so no release: the result is the table applied, then the stamps.
    i, k = pair
    (yi, zi, si), (yk, zk, sk) = view_i, view_k
    state = make_state(index=i, y=yi, z=zi, s=si)
    apply_message(state, k, yk.copy(), zk.copy(), sk.copy(), received)
    for j in range(N_T):
        action = reference_action(i, k, yi[j], zi[j], si, yk[j], zk[j], sk)
        want = {LEAVE: (yi[j], zi[j]), UPDATE: (yk[j], zk[j]), RESET: (0.0, NONE)}[action]
        assert (state.winning_bids[j], state.winners[j]) == want, j
    for n in range(N_A):
        if n == i:
            assert state.timestamps[n] == si[n]
        elif n == k:
            assert state.timestamps[n] == received
        else:
            assert state.timestamps[n] == max(si[n], sk[n])

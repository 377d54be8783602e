"""Protocols: each one's send rule, its parameters, and the protocol string form."""

from __future__ import annotations

import dataclasses

import pytest

from edcbba.protocols import (
    PROTOCOLS,
    Observation,
    Send,
    make_protocol,
    parse_protocol,
    protocol_parameters,
)


class Agent:
    """One agent of a team running ``text``: the team's protocol and its own timers."""

    def __init__(self, text, params=None):
        self.protocol = make_protocol(text, params)
        self.state = self.protocol.new_state()

    def decide(self, observation):
        return self.protocol.decide(observation, self.state)


def obs(r, changed=False, stale=False, mismatch=False, covered=False, match=False, shown=()):
    return Observation(
        r, changed, stale, mismatch, covered, digest_match=match, consistent_from=frozenset(shown)
    )


def test_cbba_always_and_ed_cbba_on_change_only():
    cbba, ed = Agent("cbba"), Agent("ed-cbba")
    assert [cbba.decide(obs(r)) for r in range(3)] == [Send.FULL] * 3
    assert ed.decide(obs(0, changed=True)) == Send.FULL
    assert ed.decide(obs(1)) == Send.NOTHING
    # Plain ED-CBBA ignores evidence of a stale neighbour: that is its weakness.
    assert ed.decide(obs(2, stale=True, mismatch=True)) == Send.NOTHING


def test_stale_variant_repeats_on_evidence():
    p = Agent("ed-cbba-stale")
    assert p.decide(obs(0)) == Send.NOTHING
    assert p.decide(obs(1, stale=True)) == Send.FULL
    assert p.decide(obs(2, changed=True)) == Send.FULL


def test_heartbeat_fills_silences_of_its_period():
    p = Agent("ed-cbba-heartbeat(period_rounds=3)")
    sent = [p.decide(obs(r, changed=(r == 0))) for r in range(10)]
    assert [r for r, s in enumerate(sent) if s == Send.FULL] == [0, 3, 6, 9]
    p = Agent("ed-cbba-heartbeat", {"period_rounds": 4})
    sent = [p.decide(obs(r, changed=r in (0, 2))) for r in range(8)]
    assert [r for r, s in enumerate(sent) if s == Send.FULL] == [0, 2, 6]


def test_digest_beacons_back_off_once_a_neighbour_shows_the_new_state():
    p = Agent("ed-cbba-digest(min_interval=1, max_interval=4, overhear=False)")
    assert p.decide(obs(0, changed=True)) == Send.FULL
    # No neighbour has shown it has the new state: beacon every round.
    assert [p.decide(obs(r)) for r in (1, 2, 3)] == [Send.DIGEST] * 3
    # A matching digest heard at round 4: intervals 2, 4, 4, ... from then on.
    actions = {r: p.decide(obs(r, match=(r == 4))) for r in range(4, 20)}
    assert [r for r, a in actions.items() if a == Send.DIGEST] == [4, 6, 10, 14, 18]
    assert p.decide(obs(20, changed=True)) == Send.FULL
    assert p.decide(obs(21)) == Send.DIGEST


def test_an_inconsistency_holds_the_beacon_at_its_shortest_until_agreement():
    p = Agent("ed-cbba-digest(min_interval=1, max_interval=4, overhear=False)")
    p.decide(obs(0, changed=True))
    for r in range(1, 20):
        p.decide(obs(r, match=(r == 1)))
    # Settled at the longest interval; a mismatching digest asks for the full state ...
    assert p.decide(obs(20, mismatch=True)) == Send.FULL
    # ... and until a digest agrees, a beacon goes out every round (RFC 6206 resets the
    # interval on each inconsistency; here it stays reset while one is known).
    assert [p.decide(obs(r)) for r in range(21, 25)] == [Send.DIGEST] * 4
    assert p.decide(obs(25, match=True)) == Send.DIGEST
    assert [p.decide(obs(r)) for r in range(26, 30)] == [
        Send.NOTHING, Send.DIGEST, Send.NOTHING, Send.NOTHING,
    ]


def test_digest_mismatch_and_stale_evidence_trigger_full_state():
    p = Agent("ed-cbba-digest(overhear=False)")
    assert p.decide(obs(0, changed=True)) == Send.FULL
    # A mismatch right after sending the full state needs no second one.
    assert p.decide(obs(1, mismatch=True)) != Send.FULL
    assert p.decide(obs(5, mismatch=True)) == Send.FULL
    assert p.decide(obs(9, stale=True)) == Send.FULL


def test_pruned_relay_is_not_sent_but_shortens_the_beacon_interval():
    p = Agent("ed-cbba-digest(max_interval=8)")
    for r in range(12):
        p.decide(obs(r, changed=(r == 0)))
    # Covered relay: nothing new for the neighbours, but listen closely again.
    assert p.decide(obs(12, changed=True, covered=True)) == Send.NOTHING
    assert p.decide(obs(13)) == Send.DIGEST
    unpruned = Agent("ed-cbba-digest(prune_relays=False)")
    assert unpruned.decide(obs(0, changed=True, covered=True)) == Send.FULL


def test_overhearing_a_full_message_equal_to_its_state_acknowledges_news():
    plain, hears = Agent("ed-cbba-digest(overhear=False)"), Agent("ed-cbba-digest")
    for p in (plain, hears):
        assert p.decide(obs(0, changed=True)) == Send.FULL
    # Round 1: a neighbour's relay (a full message) equals this agent's state.
    assert plain.decide(obs(1, shown={3})) == Send.DIGEST  # it ignores what it overheard
    assert hears.decide(obs(1, shown={3})) == Send.NOTHING  # shown back: at odds no more
    assert not hears.state.at_odds and plain.state.at_odds


def test_overhearing_skips_a_beacon_a_neighbour_made_redundant_but_never_two_in_a_row():
    p = Agent("ed-cbba-digest(overhear=True, max_interval=4)")
    p.decide(obs(0, changed=True))
    sent = {r: p.decide(obs(r, shown={1} if r == 1 else {2})) for r in range(1, 30)}
    beacons = [r for r, a in sent.items() if a == Send.DIGEST]
    # Every interval some neighbour showed the state: every other beacon is skipped.
    # Beacon times 1, 3, 7, 11, 15, ... (intervals 1, 2, 4, 4, ...): skipped at 1, 7,
    # 15, 23, sent in between.
    assert beacons == [3, 11, 19, 27]
    # Never while at odds: a mismatch holds the beacon at every round again.
    assert p.decide(obs(30, mismatch=True)) == Send.FULL
    assert [p.decide(obs(r)) for r in (31, 32, 33)] == [Send.DIGEST] * 3


def test_max_skips_bounds_the_beacons_skipped_in_a_row():
    p = Agent("ed-cbba-digest(max_interval=2, max_skips=2)")
    p.decide(obs(0, changed=True))
    sent = {r: p.decide(obs(r, shown={2})) for r in range(1, 20)}
    # Beacon times 1, 3, 5, ...: two skipped, one sent, and so on.
    assert [r for r, a in sent.items() if a == Send.DIGEST] == [5, 11, 17]
    with pytest.raises(ValueError, match="max_skips = 0"):
        make_protocol("ed-cbba-digest(max_skips=0)")


def test_overhearing_needs_the_driver_to_compare_full_messages():
    assert make_protocol("ed-cbba-digest").sync_features(4).overhears
    assert not make_protocol("ed-cbba-digest(overhear=False)").sync_features(4).overhears


@pytest.mark.parametrize(
    ("text", "name", "params"),
    [
        ("cbba", "cbba", {}),
        ("ed-cbba-heartbeat(period_rounds=10)", "ed-cbba-heartbeat", {"period_rounds": 10}),
        (" ed-cbba-digest( max_interval=4, prune_relays=False ) ", "ed-cbba-digest",
         {"max_interval": 4, "prune_relays": False}),
    ],
)  # fmt: skip
def test_protocol_strings(text, name, params):
    assert parse_protocol(text) == (name, params)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("nope", "unknown"),
        ("ed-cbba-heartbeat(period=3)", "no parameter 'period'"),
        ("ed-cbba-heartbeat(period_rounds=0)", "period_rounds = 0"),
        ("ed-cbba-digest(min_interval=4, max_interval=2)", "max_interval = 2"),
        ("ed-cbba-heartbeat(3)", "key=value"),
        ("ed-cbba-heartbeat(period_rounds=os.system)", "literal"),
    ],
)
def test_bad_protocols_name_the_problem(text, fragment):
    with pytest.raises(ValueError, match=None) as err:
        make_protocol(text)
    assert fragment in str(err.value)


def test_every_protocol_lists_its_parameters():
    assert protocol_parameters("ed-cbba-heartbeat") == {"period_rounds": 3}
    assert protocol_parameters("cbba") == {}
    for name, cls in PROTOCOLS.items():
        assert cls.summary and cls.name == name


def test_a_protocol_is_frozen_parameters_and_each_agent_keeps_its_own_timers():
    protocol = make_protocol("ed-cbba-heartbeat(period_rounds=2)")
    with pytest.raises(dataclasses.FrozenInstanceError):
        protocol.period_rounds = 5
    first, second = protocol.new_state(), protocol.new_state()
    assert protocol.decide(obs(0, changed=True), first) == Send.FULL
    # The second agent's timer did not move: it has not sent yet, so it is overdue.
    assert protocol.decide(obs(1), second) == Send.FULL
    assert protocol.decide(obs(1), first) == Send.NOTHING
    assert protocol.next_decision(first) == 2 and protocol.next_decision(second) == 3


def test_features_follow_the_parameters():
    pruned = make_protocol("ed-cbba-digest").sync_features(4)
    unpruned = make_protocol("ed-cbba-digest(prune_relays=False, break_ties=False)")
    assert pruned.pruning.carries_neighbours and pruned.break_ties
    assert not unpruned.sync_features(4).pruning.carries_neighbours
    assert not unpruned.sync_features(4).break_ties
    plain = make_protocol("ed-cbba").sync_features(4)
    assert not plain.pruning.carries_neighbours and not plain.break_ties
    assert make_protocol("ed-cbba-digest").async_features().vouches
    assert not make_protocol("cbba").async_features().vouches


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
def test_a_round_decided_at_once_is_each_agent_deciding(name):
    """Where a protocol decides a sync round at once (`Protocol.decide_round`), every
    agent's decision is its `decide` on any observation with that ``changed``: the other
    fields, its timers and the round do not move it."""
    import numpy as np

    rng = np.random.default_rng(len(name))
    changed = rng.uniform(size=60) < 0.5
    decided = make_protocol(name).decide_round(changed)
    if decided is None:
        assert name not in ("cbba", "ed-cbba")  # the two the sync driver decides at once
        return
    assert decided.shape == changed.shape
    for r in range(5):
        agents = [Agent(name) for _ in changed]
        for i, agent in enumerate(agents):
            flags = rng.uniform(size=4) < 0.5
            seen = obs(r, bool(changed[i]), *map(bool, flags), shown=rng.integers(0, 60, 3))
            assert agent.decide(seen) == decided[i]
    expected = {Send.FULL} if name == "cbba" else {Send.FULL, Send.NOTHING}
    assert set(decided.tolist()) == expected

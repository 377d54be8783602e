"""The sync consensus phase on whole broadcasts is the same computation as on deliveries.

`edcbba.sync_bulk` reads the medium's `Broadcast` records and skips Table 1 where the
sender's view equals the receiver's; every run here is made twice, once that way and
once with the medium's per-receiver deliveries (the path every other level takes), and
must match row for row: the round log, every agent's final view and timestamps.
"""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.experiment import expand
from edcbba.scenario import parse_scenario
from edcbba.simulate import simulate
from netsim import Medium

WORLD = """
name: bulk
seed: {seed}
world:
  area_m: [{side}, {side}]
  agents: {{count: {agents}, placement: {placement}{mobility}}}
  tasks: {{count: {tasks}}}
algorithm: {{protocol: {protocol}, bundle_size: {k}, termination: quiet, max_rounds: 400}}
channel: {{range_m: {range_m}, loss: {loss}}}
"""


def _both(monkeypatch, text, reader="apply_broadcasts"):
    """The run on whole broadcasts (read by ``reader`` of `edcbba.sync`), and on deliveries."""
    import edcbba.sync as sync

    spec = expand(parse_scenario(text))[0]
    calls = []
    owner = sync.DeliveredStates if reader == "of_broadcasts" else sync
    real = getattr(owner, reader)
    with monkeypatch.context() as m:
        m.setattr(owner, reader, lambda *a, **k: calls.append(1) or real(*a, **k))
        bulk = simulate(spec)
    assert calls, "the run did not read whole broadcasts"
    with monkeypatch.context() as m:
        m.setattr(Medium, "collect_broadcasts", lambda self: None)
        plain = simulate(spec)
    return bulk, plain


def _same(bulk, plain):
    assert bulk.log == plain.log
    assert bulk.channel == plain.channel
    for a, b in zip(bulk.states, plain.states, strict=True):
        np.testing.assert_array_equal(a.winning_bids, b.winning_bids)
        np.testing.assert_array_equal(a.winners, b.winners)
        np.testing.assert_array_equal(a.timestamps, b.timestamps)
        assert a.bundle == b.bundle and a.path == b.path


@pytest.mark.parametrize("protocol", ["cbba", "ed-cbba"])
@pytest.mark.parametrize(
    ("seed", "agents", "tasks", "placement", "range_m", "k"),
    [(1, 30, 60, "chained", 10, 5), (2, 12, 40, "uniform", 40, 3), (3, 40, 20, "chained", 15, 2)],
)
def test_whole_broadcasts_give_the_runs_of_deliveries(
    monkeypatch, protocol, seed, agents, tasks, placement, range_m, k
):
    if placement == "chained":
        placement += ", link_range_m: 10"
    text = WORLD.format(seed=seed, side=2 * agents, agents=agents, tasks=tasks,
                        placement=placement, range_m=range_m, k=k, protocol=protocol,
                        loss="{model: none}", mobility="")  # fmt: skip
    bulk, plain = _both(monkeypatch, text)
    _same(bulk, plain)
    assert bulk.log.total.broadcasts > 0


@pytest.mark.parametrize("protocol", ["cbba", "ed-cbba"])
def test_whole_broadcasts_under_loss_and_motion(monkeypatch, protocol):
    # Lost messages leave views apart for longer; moving agents change who hears whom.
    text = WORLD.format(seed=7, side=80, agents=15, tasks=30, placement="uniform", range_m=30,
                        k=3, protocol=protocol, loss="{model: bernoulli, p: 0.3}",
                        mobility=", speed_mps: 3, mobility: {model: random_waypoint}")  # fmt: skip
    bulk, plain = _both(monkeypatch, text)
    _same(bulk, plain)
    assert bulk.channel["drops_loss"] > 0


@pytest.mark.parametrize(
    "protocol",
    ["ed-cbba-stale", "ed-cbba-heartbeat(period_rounds=3)", "ed-cbba-digest",
     "ed-cbba-digest(prune_relays=False)"],
)  # fmt: skip
@pytest.mark.parametrize(
    ("seed", "agents", "placement", "range_m", "loss"),
    [(1, 30, "chained, link_range_m: 10", 10, "{model: none}"),
     (2, 20, "uniform", 30, "{model: bernoulli, p: 0.3}"),
     (3, 25, "chained, link_range_m: 10", 15, "{model: gilbert_elliott, p_good_to_bad: 0.1}")],
)  # fmt: skip
def test_deliveries_made_of_whole_broadcasts_give_the_runs_of_the_radios_deliveries(
    monkeypatch, protocol, seed, agents, placement, range_m, loss
):
    """Stale evidence, relay pruning, overhearing and the tie-break read each delivery:
    their arrays made of the round's broadcasts (`DeliveredStates.of_broadcasts`) give
    the run that the radios' deliveries give. The heartbeat reads only the states."""
    text = WORLD.format(seed=seed, side=2 * agents, agents=agents, tasks=2 * agents,
                        placement=placement, range_m=range_m, k=3, protocol=protocol,
                        loss=loss, mobility="")  # fmt: skip
    plain_reader = protocol.startswith("ed-cbba-heartbeat")
    reader = "apply_broadcasts" if plain_reader else "of_broadcasts"
    bulk, plain = _both(monkeypatch, text, reader=reader)
    _same(bulk, plain)
    assert bulk.log.total.broadcasts > 0
    if "digest" in protocol:
        assert bulk.log.total.digests > 0


def test_relay_pruning_sees_the_same_causes_from_whole_broadcasts(monkeypatch):
    """Each round, per agent, the messages that changed it (sender, round made) are
    the same whether the round's deliveries were the radios' or made of broadcasts."""
    import edcbba.protocols.features as features

    seen = []
    real = features.covered_relays

    def covered_relays(team, changed, last_bids, last_winners, causes, heard):
        seen.append([sorted((m.sender, m.payload.round_index) for m in got) for got in causes])
        return real(team, changed, last_bids, last_winners, causes, heard)

    monkeypatch.setattr(features, "covered_relays", covered_relays)
    text = WORLD.format(seed=8, side=60, agents=30, tasks=60, placement="chained, link_range_m: 10",
                        range_m=10, k=3, protocol="ed-cbba-digest",
                        loss="{model: bernoulli, p: 0.2}", mobility="")  # fmt: skip
    bulk, plain = _both(monkeypatch, text, reader="of_broadcasts")
    _same(bulk, plain)
    half = len(seen) // 2
    assert half > 10 and seen[:half] == seen[half:]
    assert sum(len(got) for causes in seen[:half] for got in causes) > 100


@pytest.mark.parametrize(("agents", "placement"), [(60, "chained, link_range_m: 10"),
                                                    (40, "uniform")])
def test_quiet_rounds_replayed_from_a_window_give_the_timestamps_of_every_merge(
    monkeypatch, agents, placement
):
    """CBBA's quiet rounds (N_a of them) put their timestamp merges off and replay only
    the last D + 1 at the end: the final timestamps are those of merging every round."""
    import edcbba.sync_bulk as sync_bulk

    replays = []
    real = sync_bulk.QuietRounds.replay

    def replay(self, team, digests):
        replays.append((len(self.rounds), self.rounds.maxlen))
        real(self, team, digests)

    monkeypatch.setattr(sync_bulk.QuietRounds, "replay", replay)
    text = WORLD.format(seed=4, side=2 * agents, agents=agents, tasks=2 * agents,
                        placement=placement, range_m=10 if agents == 60 else 30, k=4,
                        protocol="cbba", loss="{model: none}", mobility="")  # fmt: skip
    bulk, plain = _both(monkeypatch, text)
    _same(bulk, plain)
    # One quiet stretch to the end of the run, longer than the window replayed.
    skipped = bulk.log.rounds - bulk.log.convergence_round if bulk.log.convergence_round else 0
    assert len(replays) == 1 and replays[0][0] == replays[0][1] < skipped


@pytest.mark.parametrize("protocol", ["cbba", "ed-cbba"])
def test_a_quiet_round_that_repeats_the_first_is_recognised_without_its_pairs(
    monkeypatch, protocol
):
    """After the first quiet round, each one that repeats it (the same receiver arrays
    from the same senders) is logged from its broadcasts alone, to the same run."""
    import edcbba.sync_bulk as sync_bulk

    seen = []
    real = sync_bulk.QuietRounds.repeats

    def repeats(self, *args, **kwargs):
        seen.append(real(self, *args, **kwargs))
        return seen[-1]

    monkeypatch.setattr(sync_bulk.QuietRounds, "repeats", repeats)
    text = WORLD.format(seed=5, side=80, agents=40, tasks=80, placement="chained, link_range_m: 10",
                        range_m=10, k=4, protocol=protocol, loss="{model: none}",
                        mobility="")  # fmt: skip
    bulk, plain = _both(monkeypatch, text)
    _same(bulk, plain)
    if protocol == "cbba":  # every quiet round but the first repeats it
        quiet = bulk.log.rounds - bulk.log.convergence_round
        assert seen.count(True) >= quiet - 2 > 0
    else:  # ED-CBBA sends nothing once quiet
        assert seen.count(True) == 0


def test_the_medium_offers_whole_broadcasts_only_where_it_makes_no_delivery_objects():
    import simpy

    from netsim import channel_config_from_mapping

    positions = np.array([[0.0, 0.0], [5.0, 0.0], [50.0, 0.0]])
    ideal = Medium(simpy.Environment(), channel_config_from_mapping({"range_m": 10}), positions,
                   np.random.default_rng(0))  # fmt: skip
    take = ideal.collect_broadcasts()
    assert take is not None
    ideal.radio(0).send("m", 40)
    ideal.env.run(until=1.0)
    (b,) = take()
    assert b.sender == 0 and b.payload == "m" and b.receivers.tolist() == [1]
    assert ideal.radio(1).take_arrived() == [] and ideal.counts()["receptions"] == 1
    assert take() == []
    csma = Medium(simpy.Environment(), channel_config_from_mapping({"preset": "wifi-6mbps"}),
                  positions, np.random.default_rng(0))  # fmt: skip
    assert csma.collect_broadcasts() is None


def test_a_whole_broadcast_is_handed_out_once_its_frame_has_ended():
    """As its end event would have delivered it: not while on the air, then with the same
    arrivals the deliveries carry; receptions count when it is handed out."""
    import simpy

    from netsim import FrameTrace, channel_config_from_mapping

    positions = np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 0.0], [50.0, 0.0]])
    config = channel_config_from_mapping({"range_m": 10, "bitrate_bps": 1000})
    bulk, plain = (Medium(simpy.Environment(), config, positions, np.random.default_rng(0))
                   for _ in range(2))  # fmt: skip
    take = bulk.collect_broadcasts()
    for medium in (bulk, plain):
        medium.radio(0).send("first", 10)  # 80 ms on the air at 1 kb/s
        medium.radio(2).send("second", 5)
    bulk.env.run(until=0.03)  # both on the air (40 and 80 ms)
    assert take() == [] and bulk.counts()["receptions"] == 0
    bulk.env.run(until=0.06)
    got = take()
    assert [b.payload for b in got] == ["second"]
    bulk.env.run(until=1.0)
    plain.env.run(until=1.0)
    got += take()
    assert [b.payload for b in got] == ["second", "first"]
    arrived = [d for r in range(4) for d in plain.radio(r).take_arrived()]
    for b in got:
        deliveries = [d for d in arrived if d.sender == b.sender]
        assert b.receivers.tolist() == [d.receiver for d in deliveries]
        assert b.arrivals_s.tolist() == [d.arrival_s for d in deliveries]
    assert bulk.counts() == plain.counts()
    traced = Medium(simpy.Environment(), config, positions, np.random.default_rng(0),
                    FrameTrace(4))  # fmt: skip
    assert traced.collect_broadcasts() is None

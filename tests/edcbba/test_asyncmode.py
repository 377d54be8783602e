"""Asynchronous mode: agents react to messages as they arrive (ACBBA rules)."""

from __future__ import annotations

import pytest

from edcbba.run import RunSpec, run_one
from tests.conftest import scenario

LINE = """
seed: 1
world:
  agents: {{count: 3, placement: explicit, positions: [[10, 10], [15, 10], [20, 10]]}}
  tasks: {{count: 3, placement: explicit, positions: [[12, 30], [18, 30], [30, 10]]}}
algorithm: {{protocol: "{protocol}", bundle_size: 1, mode: async, max_rounds: 30}}
channel: {{range_m: 10, loss: {{model: none}}}}
"""


@pytest.mark.parametrize("protocol", ["cbba", "ed-cbba", "ed-cbba-digest", "ed-cbba-stale"])
def test_a_line_of_three_agrees_without_rounds(protocol):
    run = run_one(RunSpec(scenario(LINE.format(protocol=protocol)), 0)).run
    assert run["converged"] and run["conflicts"] == 0
    assert run["assigned_tasks"] == 3
    # Agreement takes a few message times, not rounds: frames are milliseconds long.
    assert run["convergence_time_s"] < 1.0
    assert run["mode"] == "async"


def test_quiet_rule_in_time():
    text = LINE.format(protocol="ed-cbba").replace(
        "max_rounds: 30", "max_rounds: 30, quiet_rounds: 5, round_s: 2.0"
    )
    run = run_one(RunSpec(scenario(text), 0)).run
    # The run ends quiet_rounds * round_s = 10 s after the last change.
    assert 10.0 <= run["rounds"] * 2.0 <= 12.0


def test_an_agent_vouches_for_its_own_bids_when_it_sends():
    import numpy as np

    from edcbba.asyncmode import _vouched

    times = np.array([0.5, 1.0, 2.0, 3.0])
    winners = np.array([1, 2, 1, -1])
    sent = _vouched(times, winners, 1, 9.0)
    # Its own claims (tasks 0 and 2) carry the sending time; the rest keep theirs.
    assert sent.tolist() == [9.0, 1.0, 9.0, 3.0]
    # Its table keeps the bid times.
    assert times.tolist() == [0.5, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("protocol", ["cbba", "ed-cbba-stale"])
def test_a_delivery_that_arrives_as_another_event_wakes_the_agent_is_not_lost(
    monkeypatch, protocol
):
    """Every delivery put into an inbox is applied by its agent, or still there at the end.

    A wake-up by a timer in the same instant as an arrival once consumed that delivery
    unread (dozens of them in the first async-loss runs at p = 0.1).
    """
    from pathlib import Path

    from edcbba import asyncmode
    from edcbba.experiment import expand
    from edcbba.scenario import load_scenario
    from edcbba.simulate import simulate

    applied, radios = [0], {}
    apply, handle = asyncmode.acbba_apply, asyncmode._AsyncAgent.handle_arrived

    def counting_apply(*args, **kwargs):
        applied[0] += 1
        return apply(*args, **kwargs)

    def noting_radio(self, changed):
        radios[self.index] = self.radio
        return handle(self, changed)

    monkeypatch.setattr(asyncmode, "acbba_apply", counting_apply)
    monkeypatch.setattr(asyncmode._AsyncAgent, "handle_arrived", noting_radio)
    sc, _ = load_scenario(Path(__file__).parents[2] / "scenarios" / "async-loss.yaml")
    spec = next(
        s for s in expand(sc)
        if dict(s.swept) == {"channel.loss.p": 0.1, "algorithm.protocol": protocol}
    )  # fmt: skip
    outcome = simulate(spec)
    left = sum(len(radio.inbox) for radio in radios.values())
    assert outcome.channel["receptions"] > 1000
    # No digests in these protocols: every delivery is a full message to apply.
    assert applied[0] + left == outcome.channel["receptions"]


def _async_loss_world(seed: int, protocol: str, max_rounds: int):
    """The async-loss layout, lossless, one protocol, ended at agreement."""
    from pathlib import Path

    import yaml

    data = yaml.safe_load((Path(__file__).parents[2] / "scenarios" / "async-loss.yaml").read_text())
    data.pop("sweep")
    data["seed"] = seed
    data["algorithm"].update(protocol=protocol, termination="oracle", max_rounds=max_rounds)
    data["channel"]["loss"]["p"] = 0.0
    return scenario(yaml.safe_dump(data))


@pytest.mark.parametrize("replicate", [0, 2, 4, 13, 22])
def test_acbba_storm_worlds_agree(replicate):
    """Five lossless async-loss worlds (seed 4242) where ACBBA once stormed to the cap.

    Two holders of a task alternated at the agents between them, 90,000 to 114,000
    frames, 3 to 7 tasks held twice at the end: the higher, older claim, taken from its
    holder by its neighbours, lost one hop on to the lower, newer one. Taken confirmed
    (stamped with its holder's sending time) it wins there too; agreement now comes
    within about 2 s.
    """
    run = run_one(RunSpec(_async_loss_world(4242, "cbba", 20), replicate)).run
    assert run["converged"] and run["conflicts"] == 0
    assert run["convergence_time_s"] < 5.0


def test_acbba_gives_up_a_task_for_good():
    """The shipped async-loss seed, lossless, replicate 7: a claim given up stayed alive.

    Agent 1 gave a task up for a claim made before its own last message, whose copies
    of its claim its neighbours had confirmed; those copies, the newer entries, went on
    beating the claim it had taken, around it, for good. Row (i, m) now answers them with
    an empty entry stamped now.
    """
    run = run_one(RunSpec(_async_loss_world(60, "cbba", 20), 7)).run
    assert run["converged"] and run["conflicts"] == 0

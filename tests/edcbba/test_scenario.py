"""The scenario schema: defaults, sweeps, and errors that name the key and value."""

from __future__ import annotations

import pytest

from edcbba.experiment import expand
from edcbba.scenario import ScenarioError, parse_scenario

ISSUE_EXAMPLE = """
name: quick
seed: 1
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks:  {count: 20, placement: uniform, value: 100, duration_s: 0}
algorithm: {protocol: ed-cbba, mode: sync, bundle_size: 2, discount_per_s: 0.01, round_s: 1.0,
            max_rounds: 500}
channel: {range_m: 10, bitrate_bps: 250000, loss: {model: bernoulli, p: 0.1}}
sweep:
  world.agents.count: [5, 10, 20]
  algorithm.protocol: [cbba, ed-cbba]
"""


def test_issue_example_expands_to_product_times_replicates():
    sc = parse_scenario(ISSUE_EXAMPLE)
    specs = expand(sc)
    assert len(specs) == 3 * 2 * 20
    counts = {dict(s.swept)["world.agents.count"] for s in specs}
    assert counts == {5, 10, 20}
    first = specs[0].scenario
    assert first.world.agents.count == 5 and first.algorithm.protocol == "cbba"
    assert first.sweep == {}
    assert len({s.run_id for s in specs}) == len(specs)


def test_run_id_is_stable_and_ignores_the_name():
    a = expand(parse_scenario(ISSUE_EXAMPLE))[7].run_id
    b = expand(parse_scenario(ISSUE_EXAMPLE.replace("name: quick", "name: other")))[7].run_id
    assert a == b


@pytest.mark.parametrize(
    ("text", "names"),
    [
        ("world: {agents: {count: -3}}", ["world.agents.count", "-3", "greater than 0"]),
        ("world: {agents: {count: ten}}", ["world.agents.count", "'ten'", "integer"]),
        ("algorithm: {bundle_size: 0}", ["algorithm.bundle_size", "0", "greater than 0"]),
        ("channel: {loss: {model: bernoulli, p: 1.0}}", ["channel.loss.p", "1.0", "[0.0, 1.0)"]),
        ("channel: {mac: {kind: tdma}}", ["channel.mac.kind", "tdma", "csma"]),
        ("channel: {range_m: 10, interference_range_m: 5}", ["channel.interference_range_m", "5"]),
        ("channel: {preset: wifi}", ["channel.preset", "wifi-6mbps"]),
        ("channel: {phy: {tx_power_dbm: loud}}", ["channel.phy.tx_power_dbm", "loud"]),
        ("channel: {loss: {model: bernoulli, p: -0.1}}", ["channel.loss.p", "-0.1"]),
        ("channel: {loss: {model: fancy}}", ["channel.loss.model", "fancy", "bernoulli"]),
        ("algorithm: {protocol: acbba}", ["algorithm.protocol", "acbba", "cbba, ed-cbba"]),
        ("wrld: {}", ["wrld", "unknown key"]),
        ("world: {agents: {cuont: 3}}", ["world.agents.cuont", "unknown key"]),
        ("sweep: {world.agents.cuont: [1]}", ["world.agents.cuont", "count"]),
        ("sweep: {world.agents.count: []}", ["world.agents.count", "empty"]),
        ("sweep: {world.agents.count: [3, 0]}", ["world.agents.count", "0"]),
        ("sweep: {seed: [1, 2]}", ["seed", "cannot be swept"]),
        (
            "world: {agents: {count: 2, placement: explicit, positions: [[1, 1]]}}",
            ["world.agents.positions", "1 points", "count is 2"],
        ),
        (
            "world: {tasks: {count: 1, placement: explicit, positions: [[500, 1]]}}",
            ["world.tasks.positions[0]", "outside"],
        ),
        ("- a\n- b", ["mapping"]),
        ("world: {agents: [unclosed", ["YAML"]),
    ],
)
def test_bad_input_names_key_value_and_what_is_allowed(text, names):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text)
    for fragment in names:
        assert fragment in str(err.value)


def test_explicit_positions_are_used():
    sc = parse_scenario(
        "world: {agents: {count: 2, placement: explicit, positions: [[1, 1], [5, 5]]}}"
    )
    assert sc.world.agents.positions == [(1.0, 1.0), (5.0, 5.0)]


def test_gilbert_elliott_by_mean_loss_and_burst_records_its_mean():
    from edcbba.measure import spec_columns

    sc = parse_scenario(
        "name: ge\nworld: {agents: {count: 3}, tasks: {count: 4}}\n"
        "channel: {loss: {model: gilbert_elliott, mean_loss: 0.2, mean_burst: 4}}\n"
        "sweep: {channel.loss.mean_loss: [0.1, 0.3]}\n"
    )
    rows = [spec_columns(spec) for spec in expand(sc)]
    assert [row["loss_mean"] for row in rows] == pytest.approx([0.1, 0.3])
    assert [row["channel.loss.mean_loss"] for row in rows] == [0.1, 0.3]
    assert {row["loss_p"] for row in rows} == {0.0}  # Bernoulli's p: not this model's
    assert rows[0]["loss_model"] == "gilbert_elliott"


def test_gilbert_elliott_time_by_mean_loss_and_burst_records_its_mean():
    from edcbba.measure import spec_columns

    sc = parse_scenario(
        "name: ge-time\nworld: {agents: {count: 3}, tasks: {count: 4}}\n"
        "channel: {loss: {model: gilbert_elliott_time, mean_loss: 0.2, mean_burst_s: 4}}\n"
        "sweep: {channel.loss.mean_loss: [0.1, 0.3]}\n"
    )
    rows = [spec_columns(spec) for spec in expand(sc)]
    assert [row["loss_mean"] for row in rows] == pytest.approx([0.1, 0.3])
    assert [row["channel.loss.mean_loss"] for row in rows] == [0.1, 0.3]
    assert {row["loss_model"] for row in rows} == {"gilbert_elliott_time"}
    assert [spec.scenario.channel_config.loss.mean_good_s for spec in expand(sc)] == (
        pytest.approx([36.0, 4.0 * 0.7 / 0.3])
    )

"""Traced runs: the same results as untraced ones, and frame rows that add up to the counters."""

from __future__ import annotations

import numpy as np
import pytest

from edcbba.messages import AsyncState, DigestMessage, StateMessage, decode_state
from edcbba.run import RunSpec, run_one, simulate
from edcbba.scenario import parse_scenario
from edcbba.schema import table_columns
from edcbba.trace import payload_bytes, payload_kind
from netsim.trace import OUTCOMES

BASE = """
name: traced
seed: 5
world:
  agents: {{count: 7, placement: chained, link_range_m: 10}}
  tasks: {{count: 9}}
algorithm: {{protocol: {protocol}, bundle_size: 2, mode: {mode}}}
channel: {channel}
"""

#: (protocol, mode, channel): the default level, the contention levels, fragments.
CASES = {
    "default-sync": ("ed-cbba-digest", "sync", "{range_m: 10, loss: {model: bernoulli, p: 0.3}}"),
    "default-async": ("cbba", "async", "{range_m: 10, loss: {model: bernoulli, p: 0.2}}"),
    "unit-disk-csma": (
        "cbba",
        "sync",
        "{preset: wifi-6mbps, reception: unit_disk, range_m: 10}",
    ),
    "sinr-fading-async": ("ed-cbba", "async", "{preset: wifi-6mbps, phy: {fading: rayleigh}}"),
    "fragments-802154": (
        "ed-cbba-digest",
        "sync",
        "{preset: 802.15.4, max_frame_bytes: 60, loss: {model: bernoulli, p: 0.1}}",
    ),
}


def _spec(case: str, replicate: int = 0) -> RunSpec:
    protocol, mode, channel = CASES[case]
    text = BASE.format(protocol=protocol, mode=mode, channel=channel)
    return RunSpec(parse_scenario(text), replicate)


def _message_outcomes(rows: list[tuple]) -> dict[str, int]:
    """Per (message, receiver): unfinished if a frame is, else its first drop, else delivered."""
    columns = table_columns("frames")
    message, receiver, outcome = (columns.index(c) for c in ("message", "receiver", "outcome"))
    pairs: dict[tuple[int, int], str] = {}
    for row in rows:
        key = (row[message], row[receiver])
        previous = pairs.get(key, "delivered")
        if "unfinished" in (previous, row[outcome]):
            pairs[key] = "unfinished"
        elif previous == "delivered":
            pairs[key] = row[outcome]
    counts = dict.fromkeys(OUTCOMES, 0)
    for value in pairs.values():
        counts[value] += 1
    return counts


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_traced_run_has_the_same_rows(case):
    spec = _spec(case)
    plain, traced = run_one(spec), run_one(spec, trace=True)
    assert plain.frames == []
    drop = {"wall_time_s"}
    assert {k: v for k, v in plain.run.items() if k not in drop} == {
        k: v for k, v in traced.run.items() if k not in drop
    }
    for table in ("assignments", "world", "rounds"):
        assert getattr(plain, table) == getattr(traced, table)


@pytest.mark.parametrize("case", sorted(CASES))
def test_frame_rows_add_up_to_the_counters(case):
    result = run_one(_spec(case), trace=True)
    run, rows = result.run, result.frames
    columns = table_columns("frames")
    assert rows and all(len(row) == len(columns) for row in rows)
    assert {row[0] for row in rows} == {run["run_id"]}
    frame = columns.index("frame")
    assert len({row[frame] for row in rows}) == run["frames_total"]
    assert len({row[columns.index("message")] for row in rows}) == run["transmissions"]
    counts = _message_outcomes(rows)
    assert counts["delivered"] == run["receptions"]
    for name in OUTCOMES[1:-1]:
        assert counts[name] == run[f"drops_{name}"], name
    # Each frame has one row per agent but its sender.
    assert len(rows) == run["frames_total"] * (run["n_agents"] - 1)
    if run["frames_total"] == run["transmissions"]:
        outcome = columns.index("outcome")
        by_row = dict.fromkeys(OUTCOMES, 0)
        for row in rows:
            by_row[row[outcome]] += 1
        assert by_row == counts


@pytest.mark.parametrize("case", sorted(CASES))
def test_counts_to_agreement_are_the_frames_that_started_before_it(case):
    """frames, frame_bytes and airtime_s: the trace's frames that started before agreement."""
    result = run_one(_spec(case), trace=True)
    run, columns = result.run, table_columns("frames")
    upto = ("frames", "frame_bytes", "airtime_s", "broadcasts", "digests", "bytes_sent")
    if not run["converged"]:  # 802.15.4 fragments at this load: never agrees
        assert case == "fragments-802154"
        assert all(run[name] is None for name in upto)
        assert run["frames_total"] > 0
        return
    first: dict[int, tuple] = {}
    for row in result.frames:
        first.setdefault(row[columns.index("frame")], row)
    start, end = columns.index("t_start_s"), columns.index("t_end_s")
    t = run["convergence_time_s"]
    before = [row for row in first.values() if row[start] < t]
    if run["mode"] == "async":
        # Async: a frame that started in the agreement's instant, ahead of the change
        # that completed it in event order, is counted too.
        at = [row for row in first.values() if row[start] == t]
        before += at[: run["frames"] - len(before)]
    assert 0 < len(before) == run["frames"] <= run["frames_total"]
    assert sum(row[columns.index("bytes")] for row in before) == run["frame_bytes"]
    airtime = sum(row[end] - row[start] for row in before)
    assert run["airtime_s"] == pytest.approx(airtime, rel=1e-9)
    assert run["broadcasts"] <= run["broadcasts_total"]
    assert run["digests"] <= run["digests_total"]


def test_kinds_count_the_messages_sent():
    """At the default level every message goes on the air: kinds count them."""
    result = run_one(_spec("default-sync"), trace=True)
    columns = table_columns("frames")
    message, kind = columns.index("message"), columns.index("kind")
    kinds = {row[message]: row[kind] for row in result.frames}
    assert sum(k == "full" for k in kinds.values()) == result.run["broadcasts_total"]
    assert sum(k == "digest" for k in kinds.values()) == result.run["digests_total"] > 0


def test_fragments_are_recorded_per_frame():
    result = run_one(_spec("fragments-802154"), trace=True)
    assert result.run["frames_total"] > result.run["transmissions"]
    sizes = {row[table_columns("frames").index("bytes")] for row in result.frames}
    assert max(sizes) <= 60


def test_payload_kinds_and_encodings():
    snapshot = (np.ones((2, 3)), np.full((2, 3), -1), np.zeros((2, 2)))
    full = StateMessage(snapshot, 1, 0, np.array([True, False]))
    assert payload_kind(full) == "full" and payload_kind(DigestMessage(0, 7, 0)) == "digest"
    kind, data = payload_bytes(full)
    assert kind == "full" and decode_state(data[:-1])[0] == 1 and data[-1] == 0b1000_0000
    asynchronous = AsyncState(0, np.ones(3), np.zeros(3, int), np.zeros(2), 0.5)
    assert payload_bytes(asynchronous)[0] == "full"
    assert payload_bytes(DigestMessage(3, 7, 0)) == (
        "digest",
        payload_bytes(DigestMessage(3, 7, 0))[1],
    )
    with pytest.raises(TypeError):
        payload_bytes(object())


def test_the_trace_keeps_no_payload():
    """Only the kind of each frame's payload is kept, not the payload (or its snapshot)."""
    outcome = simulate(_spec("default-sync"), trace=True)
    assert outcome.trace is not None
    assert set(outcome.trace.info()) <= {"full", "digest"}

"""The loss-robust protocols on lossy and ideal channels, against plain ED-CBBA and CBBA."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from edcbba.messages import digest_message_bytes, state_digest, state_message_bytes
from edcbba.protocols import PROTOCOLS
from edcbba.run import RunSpec, run_one
from tests.conftest import scenario


def _spec(protocol: str, replicate: int, p: float, n_agents=12, n_tasks=30, k=3) -> RunSpec:
    # Without loss, p is not given: a key the loss model does not read is an error.
    loss = f"{{model: bernoulli, p: {p}}}" if p else "{model: none}"
    sc = scenario(
        f"""
seed: 31
world: {{agents: {{count: {n_agents}, placement: chained}}, tasks: {{count: {n_tasks}}}}}
algorithm: {{protocol: "{protocol}", bundle_size: {k}, max_rounds: 600}}
channel: {{range_m: 10, loss: {loss}}}
"""
    )
    return RunSpec(sc, replicate)


def test_overhearing_cuts_digests_and_still_agrees_under_loss():
    """Acknowledgement by overhearing: fewer digests, the same full messages' role."""
    plain = [run_one(_spec("ed-cbba-digest(overhear=False)", r, 0.4)).run for r in range(8)]
    hears = [run_one(_spec("ed-cbba-digest", r, 0.4)).run for r in range(8)]
    assert all(r["converged"] and r["conflicts"] == 0 for r in hears)
    digests = sum(r["digests_total"] for r in plain)
    assert sum(r["digests_total"] for r in hears) < 0.7 * digests
    assert sum(r["frames_total"] for r in hears) < sum(r["frames_total"] for r in plain)


def test_digest_protocol_converges_where_plain_ed_cbba_stalls():
    rows = {
        protocol: [run_one(_spec(protocol, r, 0.4)).run for r in range(12)]
        for protocol in ("cbba", "ed-cbba", "ed-cbba-digest")
    }
    robust = rows["ed-cbba-digest"]
    assert all(r["converged"] and r["conflicts"] == 0 for r in robust)
    assert sum(r["converged"] for r in rows["ed-cbba"]) < 12  # it does stall: seen, not hidden
    cbba_full = sum(r["broadcasts_total"] for r in rows["cbba"])
    robust_full = sum(r["broadcasts_total"] for r in robust)
    assert robust_full < 0.6 * cbba_full
    cbba_bytes = sum(r["bytes_sent_total"] for r in rows["cbba"])
    assert sum(r["bytes_sent_total"] for r in robust) < 0.6 * cbba_bytes
    # Bytes are counted per kind: full messages (with the neighbour bitmap) plus digests.
    for r in robust:
        assert r["bytes_sent_total"] == (
            r["broadcasts_total"] * r["message_bytes"] + r["digests_total"] * r["digest_bytes"]
        )
        assert r["message_bytes"] == state_message_bytes(30, 12) + 2


@pytest.mark.parametrize("protocol", sorted(PROTOCOLS))
@pytest.mark.parametrize("k", [1, 3])
def test_on_the_ideal_channel_every_protocol_allocates_as_cbba(protocol, k):
    for replicate in range(3):
        base = run_one(_spec("cbba", replicate, 0.0, k=k))
        other = run_one(_spec(protocol, replicate, 0.0, k=k))
        strip = lambda rows: [(a["agent"], a["task"], a["bid"]) for a in rows]  # noqa: E731
        assert strip(other.assignments) == strip(base.assignments)
        if protocol == "ed-cbba-digest":
            # Pruned relays: a neighbour that merges differently may need one more round.
            assert other.run["convergence_round"] <= base.run["convergence_round"] + 2
        else:
            assert other.run["convergence_round"] == base.run["convergence_round"]


def test_digest_encoding():
    y, z = np.array([1.0, 2.0]), np.array([0, -1])
    assert state_digest(y, z) == state_digest(y.copy(), z.copy())
    assert state_digest(y, z) != state_digest(y, np.array([1, -1]))
    assert digest_message_bytes() == 11


def test_protocols_command_lists_each_protocol_on_one_line():
    out = subprocess.run(
        [sys.executable, "-m", "edcbba", "protocols"], capture_output=True, text=True, check=True
    ).stdout.strip().splitlines()
    assert [line.split()[0] for line in out] == list(PROTOCOLS)
    heartbeat = next(line for line in out if line.startswith("ed-cbba-heartbeat "))
    assert "period_rounds=3" in heartbeat


def test_bad_protocol_parameter_in_a_scenario_exits_2(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text('algorithm: {protocol: "ed-cbba-heartbeat(period=3)"}')
    proc = subprocess.run(
        [sys.executable, "-m", "edcbba", "validate", str(path)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "algorithm" in proc.stderr and "period" in proc.stderr
    assert "Traceback" not in proc.stderr


def _paper_world(protocol: str) -> RunSpec:
    """World 4 of N_a = 25, K = 5 in the paper sweep (scenarios/paper-digest-ideal.yaml)."""
    sc = scenario(
        f"""
seed: 2025
world:
  area_m: [100, 100]
  agents: {{count: 25, placement: chained, link_range_m: 10, speed_mps: 1.0}}
  tasks: {{count: 100, placement: uniform, value: 100, duration_s: 0}}
algorithm: {{protocol: "{protocol}", bundle_size: 5, discount_per_s: 0.01, max_rounds: 2000}}
channel: {{range_m: 10, loss: {{model: none}}}}
"""
    )
    return RunSpec(sc, 4)


def test_equal_stamps_no_longer_deadlock_the_pruned_protocol():
    """In this world pruned relays leave four agents with a stale winner whose stamps
    equal their neighbours': Table 1 leaves both sides for ever. The tie-break ends it,
    with CBBA's allocation."""
    strip = lambda rows: [(a["agent"], a["task"], a["bid"]) for a in rows]  # noqa: E731
    base = run_one(_paper_world("cbba"))
    fixed = run_one(_paper_world("ed-cbba-digest"))
    stuck = run_one(_paper_world("ed-cbba-digest(break_ties=False)"))
    assert base.run["converged"] and fixed.run["converged"]
    assert strip(fixed.assignments) == strip(base.assignments)
    assert not stuck.run["converged"] and stuck.run["conflicts"] == 0
    assert stuck.run["disagreements"] > 0

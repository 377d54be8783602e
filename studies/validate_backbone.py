"""Validation of the backbone on random instances; prints the figures of the closing note.

1. Ideal channel, sync mode, CBBA and ED-CBBA on the same chained worlds, K = 1..4:
   conflicts, bundle sizes, N_min assigned, T <= N_min * D, agreement of CBBA with the
   independent sequential greedy allocation, agreement of ED-CBBA with CBBA, and the
   broadcast reduction counted to convergence and to termination (quiet rule, N_a rounds).
2. Bernoulli loss p = 0.3: convergence rate and rounds of CBBA and of plain ED-CBBA.

Usage: python -m studies.validate_backbone [--instances-per-k 60] [--workers 2]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from edcbba.core.greedy import sequential_greedy
from edcbba.core.score import TimeDiscountedReward
from edcbba.run import RunSpec, measure, run_one, simulate
from edcbba.scenario import parse_scenario

TEMPLATE = """
seed: 2026
world:
  agents: {{count: {n_agents}, placement: chained, link_range_m: 10}}
  tasks: {{count: {n_tasks}}}
algorithm: {{protocol: {protocol}, bundle_size: {k}}}
channel: {{range_m: 10, loss: {loss}}}
"""


def _spec(protocol, k, n_agents, n_tasks, replicate, loss="none", p=0.0) -> RunSpec:
    # Bernoulli's p only with Bernoulli loss: a key the loss model does not read is an error.
    section = f"{{model: {loss}, p: {p}}}" if loss == "bernoulli" else f"{{model: {loss}}}"
    text = TEMPLATE.format(
        protocol=protocol, k=k, n_agents=n_agents, n_tasks=n_tasks, loss=section
    )
    return RunSpec(parse_scenario(text), replicate)


def ideal_instance(args: tuple[int, int, int, int]) -> dict:
    """One world, both protocols, plus the greedy reference."""
    k, n_agents, n_tasks, replicate = args
    cbba_spec = _spec("cbba", k, n_agents, n_tasks, replicate)
    cbba_outcome = simulate(cbba_spec)
    cbba = measure(cbba_spec, cbba_outcome).run
    world, states = cbba_outcome.world, cbba_outcome.states
    ed_spec = _spec("ed-cbba", k, n_agents, n_tasks, replicate)
    ed_outcome = simulate(ed_spec)
    ed_result = measure(ed_spec, ed_outcome)
    ed, ed_states = ed_result.run, ed_outcome.states
    paths, _ = sequential_greedy(TimeDiscountedReward(world), k)
    cbba_paths = [s.path for s in states]
    return {
        "k": k,
        "ok": cbba["converged"]
        and cbba["conflicts"] == 0
        and all(len(s.bundle) <= k for s in states)
        and cbba["assigned_tasks"] == cbba["n_min"],
        "bound": cbba["convergence_round"] <= cbba["round_bound"],
        "greedy": cbba_paths == paths,
        "ed_same": cbba_paths == [s.path for s in ed_states],
        "same_rounds": cbba["convergence_round"] == ed["convergence_round"],
        "red_conv": 1 - ed["broadcasts"] / cbba["broadcasts"],
        "red_total": 1 - ed["broadcasts_total"] / cbba["broadcasts_total"],
        "ratio_bound": cbba["convergence_round"] / cbba["round_bound"],
    }


def lossy_instance(args: tuple[str, int]) -> dict:
    """One lossy run of the paper's layout (N_a = 20, K = 3, 60 tasks)."""
    protocol, replicate = args
    run = run_one(_spec(protocol, 3, 20, 60, replicate, loss="bernoulli", p=0.3)).run
    return {"protocol": protocol, **{key: run[key] for key in (
        "converged", "convergence_round", "rounds", "broadcasts", "broadcasts_total",
        "conflicts", "disagreements")}}


def main() -> None:
    """Run both studies and print their figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--instances-per-k", type=int, default=60)
    parser.add_argument("--lossy-runs", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    rng = np.random.default_rng(7)
    jobs = []
    for k in (1, 2, 3, 4):
        for replicate in range(args.instances_per_k):
            jobs.append((k, int(rng.integers(5, 21)), int(rng.integers(5, 41)), replicate))
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(ideal_instance, jobs, chunksize=4))
        lossy = list(
            pool.map(
                lossy_instance,
                [(p, r) for p in ("cbba", "ed-cbba") for r in range(args.lossy_runs)],
                chunksize=4,
            )
        )
    print(f"ideal channel, sync, chained 10 m, N_a 5..20, N_t 5..40: {len(rows)} instances")
    print(f"{'K':>2} {'n':>4} {'props':>6} {'T<=NminD':>8} {'=greedy':>8} {'ED=CBBA':>8} "
          f"{'same T':>7} {'red@conv':>9} {'red@term':>9} {'max T/bound':>11}")
    for k in (1, 2, 3, 4, None):
        sel = [r for r in rows if k is None or r["k"] == k]
        label = "all" if k is None else str(k)
        print(
            f"{label:>2} {len(sel):4d} {np.mean([r['ok'] for r in sel]):6.1%} "
            f"{np.mean([r['bound'] for r in sel]):8.1%} {np.mean([r['greedy'] for r in sel]):8.1%} "
            f"{np.mean([r['ed_same'] for r in sel]):8.1%} "
            f"{np.mean([r['same_rounds'] for r in sel]):7.1%} "
            f"{np.mean([r['red_conv'] for r in sel]):9.1%} "
            f"{np.mean([r['red_total'] for r in sel]):9.1%} "
            f"{max(r['ratio_bound'] for r in sel):11.2f}"
        )
    print()
    print(
        "Bernoulli loss p = 0.3, N_a = 20, K = 3, 60 tasks, chained 10 m, quiet rule (N_a rounds)"
    )
    for protocol in ("cbba", "ed-cbba"):
        sel = [r for r in lossy if r["protocol"] == protocol]
        conv = [r for r in sel if r["converged"]]
        stalled = [r for r in sel if not r["converged"]]
        print(
            f"{protocol:8} converged {len(conv)}/{len(sel)}; rounds to convergence mean "
            f"{np.mean([r['convergence_round'] for r in conv]) if conv else float('nan'):.1f}; "
            f"rounds to termination mean {np.mean([r['rounds'] for r in sel]):.1f}; "
            f"broadcasts to termination mean {np.mean([r['broadcasts_total'] for r in sel]):.0f}; "
            f"stalled runs with a task held twice: {sum(r['conflicts'] > 0 for r in stalled)}, "
            f"mean disagreeing tasks in stalled runs "
            f"{np.mean([r['disagreements'] for r in stalled]) if stalled else 0:.1f}"
        )


if __name__ == "__main__":
    main()

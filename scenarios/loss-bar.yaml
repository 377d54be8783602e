# The loss-robustness bar: the paper's chained layout, N_a = 20, K = 3, 60 tasks, 100
# runs per cell, the same termination rule for every protocol (quiet: no change for
# N_a rounds), Bernoulli loss p = 0.1, 0.3, 0.5. CBBA, plain ED-CBBA, ED-CBBA with a
# repeat on stale evidence, fixed heartbeats every 3 and 10 rounds, and this project's
# digest protocol with and without relay pruning.
name: loss-bar
seed: 20
replicates: 100
world:
  area_m: [100, 100]
  agents: {count: 20, placement: chained, link_range_m: 10}
  tasks: {count: 60, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, termination: quiet, max_rounds: 1000}
channel: {range_m: 10, bitrate_bps: 250000, loss: {model: bernoulli, p: 0.1}}
sweep:
  channel.loss.p: [0.1, 0.3, 0.5]
  algorithm.protocol:
    - cbba
    - ed-cbba
    - ed-cbba-stale
    - ed-cbba-heartbeat(period_rounds=3)
    - ed-cbba-heartbeat(period_rounds=10)
    - ed-cbba-digest(prune_relays=False)
    - ed-cbba-digest

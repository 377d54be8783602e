# Bursty loss of the same mean as loss-bernoulli's p = 0.1 / 0.2 / 0.3: a two-state
# Gilbert-Elliott chain per directed link with mean burst length 1/p_bad_to_good = 4
# packets, loss 0 in the good state and 1 in the bad state; stationary loss
# p_gb / (p_gb + p_bg).
name: loss-gilbert-elliott
seed: 20
replicates: 100
world:
  area_m: [100, 100]
  agents: {count: 20, placement: chained, link_range_m: 10}
  tasks: {count: 60, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, termination: quiet, max_rounds: 1000}
channel:
  range_m: 10
  bitrate_bps: 250000
  loss: {model: gilbert_elliott, p_good_to_bad: 0.02778, p_bad_to_good: 0.25, loss_good: 0.0, loss_bad: 1.0}
sweep:
  channel.loss.p_good_to_bad: [0.02778, 0.0625, 0.10714]   # mean loss 0.1, 0.2, 0.3
  algorithm.protocol:
    - cbba
    - ed-cbba
    - ed-cbba-stale
    - ed-cbba-heartbeat(period_rounds=3)
    - ed-cbba-heartbeat(period_rounds=10)
    - ed-cbba-digest

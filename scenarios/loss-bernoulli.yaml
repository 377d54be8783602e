# Packet-loss sensitivity: CBBA, plain ED-CBBA and the loss-robust variants on the paper's chained layout,
# N_a = 20, K = 3, 60 tasks, against Bernoulli loss. Plain ED-CBBA never repeats a lost
# message; this shows how often it stalls short of agreement.
name: loss-bernoulli
seed: 20
replicates: 100
world:
  area_m: [100, 100]
  agents: {count: 20, placement: chained, link_range_m: 10}
  tasks: {count: 60, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, termination: quiet, max_rounds: 1000}
channel: {range_m: 10, bitrate_bps: 250000, loss: {model: bernoulli, p: 0.0}}
sweep:
  channel.loss.p: [0.0, 0.05, 0.1, 0.2, 0.3, 0.5]
  algorithm.protocol:
    - cbba
    - ed-cbba
    - ed-cbba-stale
    - ed-cbba-heartbeat(period_rounds=3)
    - ed-cbba-heartbeat(period_rounds=10)
    - ed-cbba-digest

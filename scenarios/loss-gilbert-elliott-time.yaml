# Bursty loss in time, of the same mean as loss-bernoulli's p = 0.1 / 0.2 / 0.3: each
# directed link alternates good and bad periods of exponential length (a continuous-time
# two-state chain, loss 0 in the good state and 1 in the bad state), mean bad period
# mean_burst_s = 4 s = 4 rounds (algorithm.round_s defaults to 1 s) and mean good period
# 4 s (1 - mean_loss) / mean_loss. Unlike loss-gilbert-elliott, whose 4-packet bursts
# last as long as nobody sends on the link, a silent link here recovers in 4 s on average.
name: loss-gilbert-elliott-time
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
  loss: {model: gilbert_elliott_time, mean_loss: 0.1, mean_burst_s: 4.0}
sweep:
  channel.loss.mean_loss: [0.1, 0.2, 0.3]
  algorithm.protocol:
    - cbba
    - ed-cbba
    - ed-cbba-stale
    - ed-cbba-heartbeat(period_rounds=3)
    - ed-cbba-heartbeat(period_rounds=10)
    - ed-cbba-digest

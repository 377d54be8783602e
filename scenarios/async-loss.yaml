# Asynchronous mode (no rounds; ACBBA rules, per-task bid times): the loss-bar layout,
# N_a = 20, K = 3, 60 tasks, Bernoulli loss p = 0 / 0.1 / 0.3. An agent sends at most once
# every 50 ms; protocol timers count in rounds of 1 s; the quiet rule ends a run N_a
# seconds after the last change. `cbba` here is ACBBA: rebroadcast whenever its rules say.
name: async-loss
seed: 60
replicates: 30
world:
  area_m: [100, 100]
  agents: {count: 20, placement: chained, link_range_m: 10}
  tasks: {count: 60, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: async, bundle_size: 3, round_s: 1.0, min_interval_s: 0.05, termination: quiet, max_rounds: 300}
channel: {range_m: 10, loss: {model: bernoulli, p: 0.0}}
sweep:
  channel.loss.p: [0.0, 0.1, 0.3]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-stale, "ed-cbba-heartbeat(period_rounds=3)", ed-cbba-digest]

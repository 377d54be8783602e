# Missions over a lossy channel: the arrivals mission (0.05 tasks per second, 120 m
# range) with Bernoulli loss p = 0 to 0.5 and a 10 s failure timeout (no crash).
name: mission-loss
seed: 74
replicates: 20
world:
  area_m: [300, 300]
  agents: {count: 10, placement: uniform, speed_mps: 5.0}
  tasks: {count: 10, placement: uniform, value: 100, duration_s: 5.0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, round_s: 1.0, failure_timeout_s: 10.0}
channel: {range_m: 120, loss: {model: bernoulli, p: 0.1}}
mission: {duration_s: 300}
events:
  - {kind: task_arrivals, rate_per_s: 0.05}
sweep:
  channel.loss.p: [0.0, 0.1, 0.3, 0.5]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# Re-planning for tasks that arrive online: 10 UAVs (5 m/s, K = 3) start with 10 tasks
# (5 s each) in a 300 m square, 120 m range (multi-hop); tasks then arrive as a
# Poisson stream of 0.02 to 0.2 per second for 300 s. No failures, ideal channel.
name: mission-arrivals
seed: 71
replicates: 20
world:
  area_m: [300, 300]
  agents: {count: 10, placement: uniform, speed_mps: 5.0}
  tasks: {count: 10, placement: uniform, value: 100, duration_s: 5.0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, round_s: 1.0}
channel: {range_m: 120}
mission: {duration_s: 300}
events:
  - {kind: task_arrivals, rate_per_s: 0.05}
sweep:
  events.0.rate_per_s: [0.02, 0.05, 0.1, 0.2]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

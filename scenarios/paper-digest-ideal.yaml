# The paper's sweep at reduced replicates, CBBA against this project's loss-robust
# protocol on the ideal channel: does ed-cbba-digest allocate exactly as CBBA does?
name: paper-digest-ideal
seed: 2025
replicates: 5
world:
  area_m: [100, 100]
  agents: {count: 5, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks: {count: 100, placement: uniform, value: 100, duration_s: 0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 1, discount_per_s: 0.01, round_s: 1.0, max_rounds: 2000, termination: quiet}
channel: {range_m: 10, loss: {model: none}}
sweep:
  world.agents.count: [5, 10, 15, 20, 25, 30, 35, 40, 45, 50]
  algorithm.bundle_size: [1, 2, 3, 4, 5, 6, 7, 8]
  algorithm.protocol: [cbba, ed-cbba-digest]

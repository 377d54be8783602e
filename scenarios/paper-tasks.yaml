# How much the paper's unstated number of tasks matters: the paper-ideal setting at
# N_t = 25, 50, 100, 200 for a few team sizes and bundle sizes, CBBA and ED-CBBA on the
# same worlds. `edcbba report` gives the reduction per N_t under both counts.
name: paper-tasks
seed: 2025
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks: {count: 100, placement: uniform, value: 100, duration_s: 0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 1, discount_per_s: 0.01, round_s: 1.0, max_rounds: 2000, termination: quiet}
channel: {range_m: 10, loss: {model: none}}
sweep:
  world.tasks.count: [25, 50, 100, 200]
  world.agents.count: [10, 30, 50]
  algorithm.bundle_size: [1, 3, 5]
  algorithm.protocol: [cbba, ed-cbba]

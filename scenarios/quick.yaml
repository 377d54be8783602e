# The default scenario of `make run`: small, fast, and every part of the path exercised.
name: quick
seed: 1
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks: {count: 20, placement: uniform, value: 100, duration_s: 0}
algorithm: {protocol: ed-cbba, mode: sync, bundle_size: 2, discount_per_s: 0.01, round_s: 1.0, max_rounds: 500}
channel: {range_m: 10, bitrate_bps: 250000, loss: {model: bernoulli, p: 0.1}}
sweep:
  world.agents.count: [5, 10, 20]
  algorithm.protocol: [cbba, ed-cbba]

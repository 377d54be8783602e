# The ED-CBBA paper's setting on the ideal channel, at reduced size: chained 10 m layout
# in 100 m x 100 m, base score 100, CBBA and ED-CBBA on the same worlds, K = 1..4.
# Broadcasts are reported to convergence and to termination (quiet rule, N_a rounds).
name: ideal-bundles
seed: 4
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 30, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 1, termination: quiet}
channel: {range_m: 10, loss: {model: none}}
sweep:
  world.agents.count: [5, 10, 20, 30]
  algorithm.bundle_size: [1, 2, 3, 4]
  algorithm.protocol: [cbba, ed-cbba]

# How tight task windows change ED-CBBA's savings: the hetero-mix world with 10
# quadrotors and 10 cars, every task's service to start within [0, L] for L = 25 to
# 1000 s (the tasks lie up to 140 m away at 1 m/s).
name: hetero-windows
seed: 82
replicates: 50
world:
  area_m: [100, 100]
  agents: {types: {quad: 10, car: 10}, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks: {types: {track: 30, rescue: 30}, value: 100, duration_s: 2.0, window_s: [0, 200]}
  compatibility: {quad: [track, rescue], car: [rescue]}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, termination: quiet, max_rounds: 1000}
channel: {range_m: 10}
sweep:
  world.tasks.window_s: [[0, 25], [0, 50], [0, 100], [0, 200], [0, 1000]]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

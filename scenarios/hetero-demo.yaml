# A heterogeneous team with task windows: 3 quadrotors (3 m/s) that serve track and
# rescue tasks and 3 cars (1.5 m/s) that serve rescue tasks only, available from 0 to
# 10 s; 12 tasks of two types with their own values, durations and service windows,
# on a 30 m radio range (multi-hop). Bids are MIT-ACL's windowed score.
name: hetero-demo
seed: 80
replicates: 3
world:
  area_m: [100, 100]
  agents:
    types: {quad: 3, car: 3}
    placement: chained
    link_range_m: 30
    speed_mps: [3.0, 3.0, 3.0, 1.5, 1.5, 1.5]
    available_s: [0, 5, 10, 0, 5, 10]
  tasks:
    types: {track: 6, rescue: 6}
    value: [100, 120, 80, 100, 150, 90, 100, 100, 60, 130, 110, 70]
    duration_s: [5, 5, 10, 5, 2, 8, 5, 5, 3, 10, 6, 4]
    window_s: [[0, 60], [10, 80], [0, 200], [30, 90], [0, 40], [20, 120],
               [0, 100], [40, 140], [0, 60], [0, 200], [60, 160], [0, 90]]
  compatibility: {quad: [track, rescue], car: [rescue]}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, discount_per_s: 0.02}
channel: {range_m: 30}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# How long to wait before taking a silent neighbour for failed: the crash study at
# 0.01 crashes per second with failure_timeout_s = 3, 10 or 30 s (liveness beacons after
# a third of it): beacons and false presumptions against tasks lost and reassignment.
name: mission-timeout
seed: 72
replicates: 20
world:
  area_m: [300, 300]
  agents: {count: 10, placement: uniform, speed_mps: 5.0}
  tasks: {count: 10, placement: uniform, value: 100, duration_s: 5.0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, round_s: 1.0, failure_timeout_s: 10.0}
channel: {range_m: 120}
mission: {duration_s: 300}
events:
  - {kind: task_arrivals, rate_per_s: 0.05}
  - {kind: agent_failures, rate_per_s: 0.01}
sweep:
  algorithm.failure_timeout_s: [3.0, 10.0, 30.0]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# A mission with every event kind: 8 UAVs (5 m/s) serve 12 tasks (5 s each) in a
# 300 m square over a 120 m radio range (multi-hop), while tasks keep arriving (a
# batch of 4 at 60 s with a 90 s deadline, and a Poisson stream of 0.05 per second),
# agents 2 and 5 crash at 40 s, two agents join at 100 s, and one random crash a
# quarter of the time. A neighbour silent for 10 s is taken for failed.
name: mission-demo
seed: 70
replicates: 3
world:
  area_m: [300, 300]
  agents: {count: 8, placement: uniform, speed_mps: 5.0}
  tasks: {count: 12, placement: uniform, value: 100, duration_s: 5.0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, round_s: 1.0, failure_timeout_s: 10.0}
channel: {range_m: 120}
mission: {duration_s: 240}
events:
  - {kind: task_arrivals, rate_per_s: 0.05}
  - {at_s: 40, kind: agent_failure, agents: [2, 5]}
  - {at_s: 60, kind: task_arrival, count: 4, deadline_s: 90}
  - {at_s: 100, kind: agent_join, count: 2}
  - {kind: agent_failures, rate_per_s: 0.001}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

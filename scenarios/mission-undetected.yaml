# The crash study without failure detection: mission-failures (same seed, worlds,
# arrivals and crashes) with no algorithm.failure_timeout_s, so no agent ever releases
# a crashed agent's tasks and no protocol pays liveness beacons: what noticing costs
# and what it saves, against docs/missions/failures.
name: mission-undetected
seed: 72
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
  - {kind: agent_failures, rate_per_s: 0.01}
sweep:
  events.1.rate_per_s: [0.0, 0.005, 0.01, 0.02]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

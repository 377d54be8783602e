# Agents that crash: the arrivals mission (0.05 tasks per second) with crashes as a
# Poisson stream of 0 to 0.02 per second (a crash picks a live agent at random) and a
# 10 s failure timeout, so each protocol pays to notice a silent neighbour: CBBA with
# its round messages, the others with liveness beacons after 3 s of silence.
name: mission-failures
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
  events.1.rate_per_s: [0.0, 0.005, 0.01, 0.02]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

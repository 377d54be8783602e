# Links that come and go because the agents fly their paths: the arrivals mission
# (0.05 tasks per second) at 2 to 20 m/s, 60 m range in a 300 m square, so the
# multi-hop graph changes as the team spreads over the tasks; 10 s failure timeout
# (no crash: every presumption is a false one, the cost of a link that broke).
name: mission-speed
seed: 73
replicates: 20
world:
  area_m: [300, 300]
  agents: {count: 10, placement: uniform, speed_mps: 5.0}
  tasks: {count: 10, placement: uniform, value: 100, duration_s: 5.0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, round_s: 1.0, failure_timeout_s: 10.0}
channel: {range_m: 60}
mission: {duration_s: 300}
events:
  - {kind: task_arrivals, rate_per_s: 0.05}
sweep:
  world.agents.speed_mps: [2.0, 5.0, 10.0, 20.0]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

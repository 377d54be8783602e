# What the team's mix of types does to ED-CBBA's savings: 20 agents (chained, 10 m
# links in a 100 m square), 60 tasks, half "track" (quadrotors only) and half "rescue"
# (any agent), windows of 200 s, K = 3; from 19 quadrotors and a car to one quadrotor in
# four.
name: hetero-mix
seed: 81
replicates: 50
world:
  area_m: [100, 100]
  agents: {types: {quad: 15, car: 5}, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks: {types: {track: 30, rescue: 30}, value: 100, duration_s: 2.0, window_s: [0, 200]}
  compatibility: {quad: [track, rescue], car: [rescue]}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, termination: quiet, max_rounds: 1000}
channel: {range_m: 10}
sweep:
  world.agents.types: [{quad: 19, car: 1}, {quad: 15, car: 5}, {quad: 10, car: 10}, {quad: 5, car: 15}]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

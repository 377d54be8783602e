# Channel level: INET unit-disk collisions: interference range = communication range, half-duplex, jittered sends (level "collisions").
# CBBA against the loss-robust ED-CBBA variant, small chained teams.
name: channel-collisions
seed: 50
replicates: 10
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {range_m: 10, bitrate_bps: 250000, reception: unit_disk, mac: {kind: jitter, jitter_s: 0.5}}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

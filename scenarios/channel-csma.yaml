# Channel level: unit-disk collisions with a larger interference and carrier-sense range, 802.11-style broadcast DCF (level "csma").
# CBBA against the loss-robust ED-CBBA variant, small chained teams.
name: channel-csma
seed: 50
replicates: 10
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {range_m: 10, interference_range_m: 15, detection_range_m: 15, bitrate_bps: 250000, reception: unit_disk, mac: {kind: csma}}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# Channel level: 802.15.4 at 250 kbps with unslotted CSMA-CA and 127-byte frames: a state message is fragmented and lost if any fragment is lost.
# CBBA against the loss-robust ED-CBBA variant, small chained teams.
name: channel-802154
seed: 50
replicates: 10
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: 802.15.4}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# The 802.15.4 channel scenario over both backends: ns-3 3.37's LR-WPAN (unslotted
# CSMA-CA, broadcast, messages cut into 127-byte frames) and netsim on the same physics
# (preset 802.15.4-ns3: ns-3's receiver, its chunk rule and turnarounds). Every agent
# sends at the round's start, as the channel-802154 scenario has it.
name: channel-ns3-wpan
seed: 93
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: 802.15.4-ns3, backend: ns3}
sweep:
  channel.backend: [netsim, ns3]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# Collisions on: does ED-CBBA's smaller load make it converge faster in time than CBBA?
# Synchronised rounds of 1 s, INET unit-disk reception (communication = interference =
# carrier-sense range 10 m, half-duplex, overlapping frames destroyed), 802.15.4-like
# 250 kbps radio; MAC none (all frames of a round start together: pure ALOHA), jitter
# (uniform delay in [0, 500 ms]) and 802.11-style broadcast CSMA/CA. N_a = 10..50, K = 3,
# 60 tasks. Messages of 687..1007 bytes: 22..32 ms per frame at 250 kbps.
name: collisions-mac
seed: 40
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 60, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 3, termination: quiet, max_rounds: 400}
channel:
  range_m: 10
  bitrate_bps: 250000
  reception: unit_disk
  mac: {kind: none, jitter_s: 0.5}
sweep:
  world.agents.count: [10, 20, 30, 40, 50]
  channel.mac.kind: [none, jitter, csma]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

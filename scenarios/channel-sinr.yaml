# Channel level: 802.11a/g broadcast at 6 Mbps on the ns-3 default log-distance channel, SINR reception with capture, preamble detection at -82 dBm: reception range about 51.5 m (level "sinr").
# CBBA against the loss-robust ED-CBBA variant, small chained teams.
name: channel-sinr
seed: 50
replicates: 10
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: wifi-6mbps, mac: {kind: csma}}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

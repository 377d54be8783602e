# Channel level: as sinr, plus Rayleigh fading per frame and 4 dB log-normal shadowing per link (level "fading").
# CBBA against the loss-robust ED-CBBA variant, small chained teams.
name: channel-fading
seed: 50
replicates: 10
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: wifi-6mbps, phy: {fading: rayleigh, shadowing_sigma_db: 4}}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

# Channel level: a LoRa-like SF7 link (about 5.5 kbps): frames of 0.4 s, spread over a 5 s round by up to 4.5 s of jitter.
# CBBA against the loss-robust ED-CBBA variant, small chained teams.
name: channel-lora
seed: 50
replicates: 10
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 5.0, termination: quiet, max_rounds: 300}
channel: {preset: lora-sf7, mac: {kind: jitter, jitter_s: 4.5}}
sweep:
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

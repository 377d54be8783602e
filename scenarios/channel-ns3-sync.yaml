# Where the backends differ: the channel-ns3-wifi world without send jitter. Every
# agent sends at the round's start; ns-3's DCF (post-backoff: a spent backoff lets a
# frame go a DIFS after the medium turned idle) starts them together, so after the
# first round nearly every frame is lost, and netsim does the same with
# mac.post_backoff; netsim's default DCF (a fresh backoff for every frame) does not
# (channel-ns3-sync-default.yaml: these worlds with it).
name: channel-ns3-sync
seed: 91
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: wifi-6mbps, backend: ns3, mac: {post_backoff: true, sense_delay_s: 4.0e-6}}
sweep:
  channel.backend: [netsim, ns3]
  algorithm.protocol: [cbba, ed-cbba]

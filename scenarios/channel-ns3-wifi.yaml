# The same agents over ns-3 and over netsim: the channel-sinr world (10 agents, chained
# 10 m links in a 100 m square) on 802.11a at 6 Mb/s, ns-3's YANS channel, log-distance
# path loss, its AWGN error tables and preamble detection; DCF with ns-3's post-backoff
# and a 5 ms send jitter, so that the round's sends spread out. Sync rounds.
name: channel-ns3-wifi
seed: 90
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: wifi-6mbps, backend: ns3, mac: {post_backoff: true, access_jitter_s: 0.005, sense_delay_s: 4.0e-6}}
sweep:
  channel.backend: [netsim, ns3]
  algorithm.protocol: [cbba, ed-cbba, ed-cbba-digest]

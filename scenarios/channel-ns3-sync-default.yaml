# The worlds of channel-ns3-sync on netsim's default DCF (a fresh backoff for every
# frame), for the comparison in docs/ns3-crosscheck.
name: channel-ns3-sync-default
seed: 91
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: sync, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300}
channel: {preset: wifi-6mbps}
sweep:
  algorithm.protocol: [cbba, ed-cbba]

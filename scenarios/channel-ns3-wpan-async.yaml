# Async mode over both LR-WPAN backends: the channel-ns3-wpan world, agents acting on
# every message as it arrives (at most one send per 50 ms), ns-3 stopped at every
# delivery instant so that nothing is delivered out of order.
name: channel-ns3-wpan-async
seed: 94
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: async, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300, min_interval_s: 0.05}
channel: {preset: 802.15.4-ns3, backend: ns3}
sweep:
  channel.backend: [netsim, ns3]
  algorithm.protocol: [cbba, ed-cbba]

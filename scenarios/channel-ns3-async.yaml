# Async mode over both backends: the channel-ns3-wifi world, agents acting on every
# message as it arrives (at most one send per 50 ms), ns-3 stopped at every delivery
# instant so that nothing is delivered out of order.
name: channel-ns3-async
seed: 92
replicates: 20
world:
  area_m: [100, 100]
  agents: {count: 10, placement: chained, link_range_m: 10}
  tasks: {count: 20, placement: uniform, value: 100}
algorithm: {protocol: cbba, mode: async, bundle_size: 2, round_s: 1.0, termination: quiet, max_rounds: 300, min_interval_s: 0.05}
channel: {preset: wifi-6mbps, backend: ns3, mac: {post_backoff: true, access_jitter_s: 0.005, sense_delay_s: 4.0e-6}}
sweep:
  channel.backend: [netsim, ns3]
  algorithm.protocol: [cbba, ed-cbba]

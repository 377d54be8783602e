# The ED-CBBA paper's evaluation ("Results and Discussion"): a 100 m x 100 m area, a 10 m
# neighbour threshold with the chained placement that keeps the graph connected, base
# score 100, N_a = 5..50, K = 1..8, 100 runs per configuration, CBBA and ED-CBBA on the
# same worlds, synchronous rounds on an ideal (lossless, collision-free) network.
#
# The paper does not state the number of tasks. Chosen here: 100 tasks, enough that
# N_min = min(N_t, K N_a) is capped by the tasks only for the largest teams and bundles
# (see paper-tasks.yaml for how much the choice matters). Every run continues after
# agreement until the quiet rule ends it (no change for N_a rounds), so broadcasts are
# reported both to convergence and to termination.
name: paper-ideal
seed: 2025
replicates: 100
world:
  area_m: [100, 100]
  agents: {count: 5, placement: chained, link_range_m: 10, speed_mps: 1.0}
  tasks: {count: 100, placement: uniform, value: 100, duration_s: 0}
algorithm: {protocol: cbba, mode: sync, bundle_size: 1, discount_per_s: 0.01, round_s: 1.0, max_rounds: 2000, termination: quiet}
channel: {range_m: 10, loss: {model: none}}
sweep:
  world.agents.count: [5, 10, 15, 20, 25, 30, 35, 40, 45, 50]
  algorithm.bundle_size: [1, 2, 3, 4, 5, 6, 7, 8]
  algorithm.protocol: [cbba, ed-cbba]

# Heterogeneous gains: rho_i drawn uniformly in [0.05, 0.95] for every agent of every run, for
# swarms of 3, 5, 7 and 10 agents (V = 15 m/s, k = 0.1), random starts in a 600 m square.
name: random-rho
base: ../scenarios/paper-table1-d3.yaml
level: unicycle
seed: 1
runs: 1000
vary:
  agents.n: [3, 5, 7, 10]
  agents.rho: {uniform: [0.05, 0.95]}
  agents.initial: {random: {half_width: 300}}

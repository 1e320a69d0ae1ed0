# Which inputs decide the Table I case (7 agents, V = 15 m/s): Sobol' indices of settling time
# and closest approach over each agent's rho_i in [0.05, 0.95], the gain k in [0.05, 0.2] and
# the start spread (half width 100-400 m) and starts themselves. 256 Sobol' points: 3072 runs.
name: table1-sensitivity
base: ../scenarios/paper-table1-d3.yaml
level: unicycle
seed: 1
analysis: {sensitivity: {samples: 256}}
vary:
  agents.initial: {random: {half_width: [100, 400]}}
  agents.rho: {uniform: [0.05, 0.95]}
  agents.k: {uniform: [0.05, 0.2]}

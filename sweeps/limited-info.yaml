# Limited information (paper Sec. III, Fig. 5(b)): 0 to 3 of Table I's seven agents cannot see
# the target and follow their neighbour only (rho = 1). Agents 2, 5 and 7 go blind in turn, the
# others keep their Table I gains; 1000 random starts per cell.
name: limited-info
base: ../scenarios/paper-table1-d3.yaml
level: unicycle
seed: 1
runs: 1000
vary:
  agents.initial: {random: {half_width: 300}}
cells:
  - {agents.sees_target: all, agents.rho: [0.1, 0.2, 0.5, 0.6, 0.4, 0.3, 0.8]}
  - {agents.sees_target: [1, 3, 4, 5, 6, 7], agents.rho: [0.1, 1.0, 0.5, 0.6, 0.4, 0.3, 0.8]}
  - {agents.sees_target: [1, 3, 4, 6, 7], agents.rho: [0.1, 1.0, 0.5, 0.6, 1.0, 0.3, 0.8]}
  - {agents.sees_target: [1, 3, 4, 6], agents.rho: [0.1, 1.0, 0.5, 0.6, 1.0, 0.3, 1.0]}

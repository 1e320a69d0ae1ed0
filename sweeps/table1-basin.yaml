# The basin of attraction of the paper's Table I gains (7 agents, rho = [0.1 0.2 0.5 0.6 0.4 0.3
# 0.8], V = 15 m/s, k = 0.1): 1000 random starts in a 600 m square around the target. Which
# formation (d) does the swarm settle into, how often, how fast, how close do two UAVs come?
name: table1-basin
base: ../scenarios/paper-table1-d3.yaml
level: unicycle
seed: 1
runs: 1000
vary:
  agents.initial: {random: {half_width: 300}}

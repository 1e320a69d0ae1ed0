# The basin of Figs. 6-8's gains (3 agents, rho = [0.9 0.8 0.7], V = 15 m/s, k = 0.2): the paper
# notes they encircle from some starts only. 1000 random starts in a 600 m square.
name: fig6-basin
base: ../scenarios/paper-fig6-three.yaml
level: unicycle
seed: 1
runs: 1000
vary:
  agents.initial: {random: {half_width: 300}}

# The largest gain Figs. 6-8's law takes at its 1 Hz pursuit rate (rho = [0.9 0.8 0.7], V = 15
# m/s): the turn rate is held for a second, and above some k the agents overshoot and never
# settle. Bisection on k in [1, 2] in 6 steps (8 of the 65 grid values), 100 random starts each.
name: fig6-gain-boundary
base: ../scenarios/paper-fig6-three.yaml
level: unicycle
seed: 1
runs: 100
vary:
  agents.initial: {random: {half_width: 300}}
  agents.k: {boundary: {lo: 1.0, hi: 2.0, p_settled: 0.5, steps: 6}}

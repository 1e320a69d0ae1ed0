# The steady wind that breaks the formation of Figs. 6-8's gains (rho = [0.9 0.8 0.7], k = 0.2,
# V = 15 m/s) at the unicycle level: the wind blows from the north; bisection on its speed in
# [0, 4] m/s in 6 steps (8 of the 65 grid values), 100 random starts each, 800 s per run.
name: fig6-wind-boundary
base: ../scenarios/paper-fig6-three.yaml
level: unicycle
seed: 1
runs: 100
set:
  duration: 800
vary:
  agents.initial: {random: {half_width: 300}}
  wind.speed: {boundary: {lo: 0.0, hi: 4.0, p_settled: 0.5, steps: 6}}

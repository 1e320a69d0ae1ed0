# The full rig: Fig. 7's three 6-DOF Zagi flying wings (rho = [0.9 0.8 0.7], k = 0.2), each with
# its PID autopilot and its OBC process, XBee radios between them. Radio loss x steady wind from
# the north, 20 random starts per cell: how often do wind and loss push the swarm out of the
# d = 1 formation, or out of formation at all?
name: rig-sixdof-wind-loss
base: ../scenarios/paper-fig7-sixdof.yaml
level: rig
seed: 1
runs: 20
set:
  duration: 800          # s: the 6-DOF three-vehicle case settles within it (tests/test_sixdof_sitl.py)
vary:
  agents.initial: {random: {half_width: 300}}
  link.loss_probability: [0.0, 0.1, 0.3, 0.5]
  wind.steady: [[0.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [-4.0, 0.0, 0.0]]

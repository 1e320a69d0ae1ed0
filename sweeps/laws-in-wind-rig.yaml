# laws-in-wind.yaml in the full rig: three 6-DOF Zagi flying wings (Fig. 7), each with its PID
# autopilot and OBC process, XBee radios between them; the paper's law with Figs. 6-8's gains
# against Paparazzi's DCF set to the same formation, steady wind from the north of 0, 2 and
# 4 m/s, altitude layers 10 m apart (100, 110, 120 m), 50 random starts per cell, 800 s each.
name: laws-in-wind-rig
base: ../scenarios/paper-fig7-sixdof.yaml
level: rig
seed: 1
runs: 50
set:
  duration: 800
  agents.altitude: {base: 100, step: 10}
vary:
  agents.initial: {random: {half_width: 300}}
  wind.speed: [0.0, 2.0, 4.0]
cells:
  - {control.law: cyclic-pursuit}
  - control.law: dcf
    control.params:
      DCF_RADIUS: 64.86
      DCF_GAIN_K: 3
      GVF_S: -1
      DCF_NEI1_ID: [2, 1, 1]
      DCF_NEI1_SIG: [127.2251, -127.2251, 112.1466]
      DCF_NEI2_ID: [3, 3, 2]
      DCF_NEI2_SIG: [-112.1466, 120.6283, -120.6283]

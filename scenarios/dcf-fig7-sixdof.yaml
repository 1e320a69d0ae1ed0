# Paparazzi's distributed circular formation (obc/laws/dcf.py) on three 6-DOF Zagi flying wings,
# each through its PID autopilot (the course rate flown as a coordinated turn), set to the
# formation of the paper's Fig. 7 gains (d = 1, R = 64.86 m), from the same starts as
# scenarios/paper-fig7-sixdof.yaml. The gain of 3 m/rad keeps the tracked radius within
# R +- 2 * 3 * pi m, whose tightest turn (46 m at 15 m/s: 26 deg of bank) the Zagi's 30 deg
# roll limit allows.
name: dcf-fig7-sixdof
model: sixdof
duration: 800
seed: 7
target: [0.0, 0.0]
agents:
  speed: 15.0
  k: 0.2               # read by the paper's law only
  rho: [0.9, 0.8, 0.7] # the number of agents; read by the paper's law only
  initial: {random: {seed: 2, half_width: 300}}
  sees_target: all
  airframe: zagi
  altitude: 100
control:
  law: dcf
  params:
    DCF_RADIUS: 64.86
    DCF_GAIN_K: 3
    GVF_S: -1          # counter-clockwise, as the paper's swarm circles
    DCF_NEI1_ID: [2, 1, 1]
    DCF_NEI1_SIG: [127.2251, -127.2251, 112.1466]
    DCF_NEI2_ID: [3, 3, 2]
    DCF_NEI2_SIG: [-112.1466, 120.6283, -120.6283]
link:
  firmware: 802.15.4
  api_mode: 1
  baud: 115200
  range_m: 1500

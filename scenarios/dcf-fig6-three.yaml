# Paparazzi's distributed circular formation (obc/laws/dcf.py) set to the formation the paper's
# Fig. 6-8 gains settle into (rho = [0.9 0.8 0.7], k = 0.2, V = 15 m/s: d = 1, R = 64.86 m,
# separations 127.23, 120.63, 112.15 deg from UAV i to i + 1, counter-clockwise), from the same
# starts as scenarios/paper-fig6-three.yaml. A ring: each UAV hears both others' phases. The gain
# is 3 m/rad instead of Paparazzi's 10 so that the tracked radius (R +- 2 * 3 * pi m) never asks
# for more bank than a 6-DOF Zagi's 30 deg.
name: dcf-fig6-three
model: unicycle
duration: 600
seed: 7
target: [0.0, 0.0]
agents:
  speed: 15.0
  k: 0.2               # read by the paper's law only
  rho: [0.9, 0.8, 0.7] # the number of agents; read by the paper's law only
  initial: {random: {seed: 2, half_width: 300}}
  sees_target: all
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

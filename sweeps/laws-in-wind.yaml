# Which law holds its formation in wind? The paper's cyclic pursuit with Figs. 6-8's gains
# (rho = [0.9 0.8 0.7], k = 0.2, V = 15 m/s: d = 1, R = 64.86 m) against Paparazzi's distributed
# circular formation (obc/laws/dcf.py) set to the same formation (radius 64.86 m, separations
# 127.23, 120.63, 112.15 deg; gain 3 m/rad), in steady wind from the north of 0, 2, 4 and 6 m/s,
# from 1000 random starts per cell at the unicycle level (the law told the ground course and
# speed, its course rate flown as a constant-airspeed turn in the wind: swarm/laws/flight.py).
name: laws-in-wind
base: ../scenarios/paper-fig6-three.yaml
level: unicycle
seed: 1
runs: 1000
set:
  duration: 800
  agents.altitude: {base: 100, step: 10}   # layers 10 m apart: the 3-D closest approach
vary:
  agents.initial: {random: {half_width: 300}}
  wind.speed: [0.0, 2.0, 4.0, 6.0]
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

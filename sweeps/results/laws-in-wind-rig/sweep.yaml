# the sweep as resolved from laws-in-wind-rig.yaml; base_source is relative to it
name: laws-in-wind-rig
level: rig
seed: 1
runs: 50
keep: rows
base:
  name: paper-fig7-sixdof
  model: sixdof
  duration: 1000
  seed: 7
  target:
  - 0.0
  - 0.0
  agents:
    speed: 15.0
    k: 0.2
    rho:
    - 0.9
    - 0.8
    - 0.7
    initial:
      random:
        seed: 2
        half_width: 300
    sees_target: all
    airframe: zagi
    altitude: 100
  link:
    firmware: 802.15.4
    api_mode: 1
    baud: 115200
    range_m: 1500
base_source: ../scenarios/paper-fig7-sixdof.yaml
set:
  duration: 800
  agents.altitude:
    base: 100
    step: 10
vary:
  wind.speed:
  - 0.0
  - 2.0
  - 4.0
  agents.initial:
    random:
      half_width: 300.0
cells:
- control.law: cyclic-pursuit
- control.law: dcf
  control.params:
    DCF_RADIUS: 64.86
    DCF_GAIN_K: 3
    GVF_S: -1
    DCF_NEI1_ID:
    - 2
    - 1
    - 1
    DCF_NEI1_SIG:
    - 127.2251
    - -127.2251
    - 112.1466
    DCF_NEI2_ID:
    - 3
    - 3
    - 2
    DCF_NEI2_SIG:
    - -112.1466
    - 120.6283
    - -120.6283
provenance:
  version: 0.1.0+g0c437fb1e6fa
  swarm_hils: 0.1.0
  git_commit: 0c437fb1e6fa496bdeeb8c0acd340bc81ccb3bf0
  git_dirty: false
  python: 3.11.7
  numpy: 2.4.6
  pymavlink: 2.4.50
  dask: 2026.11.0
  host: vm

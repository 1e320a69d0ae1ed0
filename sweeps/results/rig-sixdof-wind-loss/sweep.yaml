# the sweep as resolved from rig-sixdof-wind-loss.yaml; base_source is relative to it
name: rig-sixdof-wind-loss
level: rig
seed: 1
runs: 20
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
vary:
  link.loss_probability:
  - 0.0
  - 0.1
  - 0.3
  - 0.5
  wind.steady:
  - - 0.0
    - 0.0
    - 0.0
  - - -2.0
    - 0.0
    - 0.0
  - - -4.0
    - 0.0
    - 0.0
  agents.initial:
    random:
      half_width: 300.0

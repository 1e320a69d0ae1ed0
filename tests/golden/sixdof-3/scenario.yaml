# the golden run's scenario as resolved; re-record: python -m swarm.rig.golden record
name: golden-sixdof-3
model: sixdof
duration: 30.0
seed: 2015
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
  - - 80.0
    - 0.0
    - 0.0
  - - -40.0
    - 69.28
    - 240.0
  - - -40.0
    - -69.28
    - 120.0
  sees_target:
  - 1
  - 2
  omega_max: null
  range_schedule: null
  altitude: 100.0
  airframe: zagi
sim:
  step: 0.002
  record_rate_hz: 5.0
  imu_rate_hz: 50.0
  gps_rate_hz: 5.0
  vision_rate_hz: 1.0
  vision_range: null
  vision_ranging: false
  lockstep_timeout: 2.0
  home:
  - 47.397742
  - 8.545594
  - 488.0
control:
  pursuit_rate_hz: 1.0
  broadcast_rate_hz: 2.0
  neighbour_timeout: 5.0
  target_timeout: 2.5
link:
  firmware: 802.15.4
  api_mode: 1
  baud: 115200
  range_m: 1500.0
  tx_power_dbm: 18.0
  sensitivity_dbm: -100.0
  path_loss_exponent: 2.45
  reference_loss_db: 40.1
  reference_distance_m: 1.0
  loss_probability: 0.0
  latency_s: 0.0
  jitter_s: 0.0
  spike_rate_hz: 0.0
  spike_duration_s: 2.0
  mac_retries: 3
  cca_threshold_dbm: -44.0
  csma_min_be: 0
  serial_buffer_bytes: 202
  flow_control: true
  seed: 0
  sync_timeout_s: 1.0
  host_jitter_s: null
  clock_drift_ppm: 0.0
  feed_host: 127.0.0.1
  feed_port: null
  tcp_host: 127.0.0.1
  tcp_base_port: null
  positions: {}
ports:
  host: 127.0.0.1
  sim: 14560
  obc_hil_base: 14600
  obc_gcs_base: 14540
  link_feed: 14590
  gcs_out: null
supervision:
  restart: true
  max_restarts: 3
  hang_timeout: 5.0
signing:
  key_file: null
  link_id: 1
sensors:
  ideal: false
wind:
  steady:
  - 1.5
  - -1.0
  - 0.0
  turbulence: null
autopilot:
  AP_RLL_KP: 0.8703677392922027
  AP_RLL_KI: 0.3404274272180492
  AP_RLL_KD: 0.1097686023954422
  AP_RLL_MAX: 0.5235987755982988
  AP_HKD: 0.0
  AP_TRN_KI: 0.2
  AP_TRN_IMAX: 0.05
  AP_PTCH_KP: -1.305551608938304
  AP_PTCH_KD: -0.26407363333514433
  AP_PTCH_MAX: 0.2617993877991494
  AP_TH_TRIM: 0.1283757345881199
  AP_DE_TRIM: -0.2957382586931716
  AP_ALT_KP: 0.07762993902787271
  AP_ALT_KI: 0.011944328673208085
  AP_ALT_ZONE: 3.372402337004946
  AP_SPD_KP: 0.3375251059100492
  AP_SPD_KI: 0.18908261571880208
  AP_DT_TRIM: 0.5675799986841253
  AP_THR_MIN: 0.0
  AP_THR_MAX: 1.0
  AP_YD_KR: 0.0
  AP_YD_PWO: 0.45
  AP_DA_MAX: 0.5236
  AP_DE_MAX: 0.5236
  AP_DR_MAX: 0.0

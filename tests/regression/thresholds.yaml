margin: 0.2
runs:
- scenario: '1'
  controller: impc
  cost_J: 0.9446
  rms_error_deg:
  - 0.0598
  - 0.07223
  - 0.01377
- scenario: '1'
  controller: tdc
  cost_J: 40.73
  rms_error_deg:
  - 0.0595
  - 0.06873
  - 0.06887
- scenario: '1'
  controller: tsmc
  cost_J: 988.4
  rms_error_deg:
  - 0.01902
  - 0.04254
  - 0.1276
- scenario: '2'
  controller: impc
  cost_J: 66.82
  rms_error_deg:
  - 1.243
  - 21.7
  - 0.01346
- scenario: '5'
  controller: impc
  cost_J: 115.3
  rms_error_deg:
  - 1.248
  - 20.96
  - 19.29
relations:
- type: cost_ratio
  scenario: '1'
  better: impc
  worse:
  - tdc
  - tsmc
  factor: 0.5
- type: max_torque
  scenarios:
  - '2'
  - '5'
  controller: impc
  limit: 2.0
- type: increasing
  scenario: ts_sweep
  controller: impc
  metric: rms_error_deg_1
  order:
  - ts0.001
  - ts0.005
  - ts0.01
  - ts0.02

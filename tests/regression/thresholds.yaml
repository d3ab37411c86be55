margin: 0.2
runs:
- scenario: '1'
  controller: impc
  cost_J: 0.8953
  rms_error_deg:
  - 0.05733
  - 0.07229
  - 0.01377
- scenario: '1'
  controller: tdc
  cost_J: 38.46
  rms_error_deg:
  - 0.06904
  - 0.06863
  - 0.06878
- scenario: '1'
  controller: tsmc
  cost_J: 888.1
  rms_error_deg:
  - 0.01752
  - 0.05323
  - 0.1559
- scenario: '2'
  controller: impc
  cost_J: 66.85
  rms_error_deg:
  - 1.265
  - 21.71
  - 0.01346
- scenario: '5'
  controller: impc
  cost_J: 115.2
  rms_error_deg:
  - 1.264
  - 20.95
  - 19.3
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

margin: 0.2
runs:
- scenario: '1'
  controller: impc
  cost_J: 0.9493
  rms_error_deg:
  - 0.0621
  - 0.07227
  - 0.01376
- scenario: '1'
  controller: tdc
  cost_J: 41.11
  rms_error_deg:
  - 0.06012
  - 0.06867
  - 0.06881
- scenario: '1'
  controller: tsmc
  cost_J: 987.3
  rms_error_deg:
  - 0.01983
  - 0.04559
  - 0.1264
- scenario: '2'
  controller: impc
  cost_J: 66.88
  rms_error_deg:
  - 1.256
  - 21.71
  - 0.01346
- scenario: '5'
  controller: impc
  cost_J: 115.2
  rms_error_deg:
  - 1.25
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

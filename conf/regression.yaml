margin: 0.2
runs:
- scenario: '1'
  controller: impc
  cost_J: 0.8953
  rms_error_deg:
  - 0.05733
  - 0.07229
  - 0.01377
  duration: 30.0
  ts: 0.001
- scenario: '1'
  controller: tdc
  cost_J: 38.46
  rms_error_deg:
  - 0.06904
  - 0.06863
  - 0.06878
  duration: 30.0
  ts: 0.001
- scenario: '1'
  controller: tsmc
  cost_J: 888.1
  rms_error_deg:
  - 0.01752
  - 0.05323
  - 0.1559
  duration: 30.0
  ts: 0.001
- scenario: '2'
  controller: impc
  cost_J: 66.85
  rms_error_deg:
  - 1.265
  - 21.71
  - 0.01346
  duration: 30.0
  ts: 0.001
- scenario: '5'
  controller: impc
  cost_J: 115.2
  rms_error_deg:
  - 1.264
  - 20.95
  - 19.3
  duration: 30.0
  ts: 0.001
- robot: planar2
  scenario: '1'
  controller: impc
  cost_J: 0.007331
  rms_error_deg:
  - 0.01947
  - 0.005599
  duration: 30.0
  ts: 0.001
- robot: planar2
  scenario: '1'
  controller: tdc
  cost_J: 0.2094
  rms_error_deg:
  - 0.01071
  - 0.01395
  duration: 30.0
  ts: 0.001
- robot: planar2
  scenario: '1'
  controller: tsmc
  cost_J: 0.2094
  rms_error_deg:
  - 0.01071
  - 0.01395
  duration: 30.0
  ts: 0.001
- robot: panda7
  scenario: '1'
  controller: impc
  cost_J: 0.2799
  rms_error_deg:
  - 0.02859
  - 0.3806
  - 0.1506
  - 0.04846
  - 0.0231
  - 0.01659
  - 0.008389
  duration: 30.0
  ts: 0.001
- robot: panda7
  scenario: '1'
  controller: tdc
  cost_J: 750.8
  rms_error_deg:
  - 0.00602
  - 0.005214
  - 0.01579
  - 0.005418
  - 0.0904
  - 0.02272
  - 0.01175
  duration: 30.0
  ts: 0.001
- robot: panda7
  scenario: '1'
  controller: tsmc
  cost_J: 126.6
  rms_error_deg:
  - 0.007091
  - 0.01319
  - 0.01598
  - 0.006065
  - 0.04302
  - 0.0394
  - 0.01901
  duration: 30.0
  ts: 0.001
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

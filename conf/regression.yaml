margin: 0.2
runs:
- scenario: '1'
  controller: impc
  cost_J: 0.871
  rms_error_deg:
  - 0.0579
  - 0.07402
  - 0.01418
  duration: 30.0
  ts: 0.001
  horizon: 15.0
- scenario: '1'
  controller: tdc
  cost_J: 46.68
  rms_error_deg:
  - 0.1897
  - 0.08593
  - 0.07414
  duration: 30.0
  ts: 0.001
- scenario: '1'
  controller: tsmc
  cost_J: 851.4
  rms_error_deg:
  - 0.06276
  - 0.07455
  - 0.1828
  duration: 30.0
  ts: 0.001
- scenario: '2'
  controller: impc
  cost_J: 155.1
  rms_error_deg:
  - 1.23
  - 33.22
  - 0.01395
  duration: 30.0
  ts: 0.001
  horizon: 15.0
- scenario: '5'
  controller: impc
  cost_J: 204.1
  rms_error_deg:
  - 1.242
  - 32.79
  - 19.3
  duration: 30.0
  ts: 0.001
  horizon: 15.0
- robot: planar2
  scenario: '1'
  controller: impc
  cost_J: 0.007339
  rms_error_deg:
  - 0.01951
  - 0.005671
  duration: 30.0
  ts: 0.001
  horizon: 15.0
- robot: planar2
  scenario: '1'
  controller: tdc
  cost_J: 0.2189
  rms_error_deg:
  - 0.01078
  - 0.01426
  duration: 30.0
  ts: 0.001
- robot: planar2
  scenario: '1'
  controller: tsmc
  cost_J: 0.2189
  rms_error_deg:
  - 0.01078
  - 0.01426
  duration: 30.0
  ts: 0.001
- robot: panda7
  scenario: '1'
  controller: impc
  cost_J: 0.2786
  rms_error_deg:
  - 0.02858
  - 0.3806
  - 0.1506
  - 0.04845
  - 0.02292
  - 0.01653
  - 0.008463
  duration: 30.0
  ts: 0.001
  horizon: 15.0
- robot: panda7
  scenario: '1'
  controller: tdc
  cost_J: 11260.0
  rms_error_deg:
  - 0.04176
  - 0.008507
  - 2.391
  - 0.005729
  - 0.08836
  - 0.0329
  - 0.01353
  duration: 30.0
  ts: 0.001
- robot: panda7
  scenario: '1'
  controller: tsmc
  cost_J: 328600.0
  rms_error_deg:
  - 0.2357
  - 0.02603
  - 0.1546
  - 0.0524
  - 0.1052
  - 0.09934
  - 0.1869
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

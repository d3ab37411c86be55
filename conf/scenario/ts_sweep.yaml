# Section V-C / Fig. 12: Scenario 1 with IMPC at four sampling periods.
# Same as the multirun `python -m impc_bench -m controller=impc ts=0.001,0.005,0.01,0.02`.
name: ts_sweep
description: "IMPC in Scenario 1 at Ts = 1, 5, 10, 20 ms"
controllers: [impc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: []
limits: {position: 2.0, velocity: 2.0, torque: 4.0}
variants:
  - {name: ts0.001, ts: 0.001}
  - {name: ts0.005, ts: 0.005}
  - {name: ts0.01, ts: 0.01}
  - {name: ts0.02, ts: 0.02}

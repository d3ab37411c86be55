# Scenario 6: Scenarios 1 (IMPC only) and 3 with N = 8, 12, 15 (Figs. 10 and 11).
# A variant's horizon wins over the top-level `horizon`.
name: "6"
description: "IMPC horizons 8, 12, 15 in Scenarios 1 and 3"
controllers: [impc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: []
limits: {position: 2.0, velocity: 2.0, torque: 4.0}
variants:
  - {name: s1_N8, horizon: 8, tighten: [], limits: {position: 2.0, velocity: 2.0, torque: 4.0}}
  - {name: s1_N12, horizon: 12, tighten: [], limits: {position: 2.0, velocity: 2.0, torque: 4.0}}
  - {name: s1_N15, horizon: 15, tighten: [], limits: {position: 2.0, velocity: 2.0, torque: 4.0}}
  - {name: s3_N8, horizon: 8, tighten: [position], limits: {position: 1.1, velocity: 2.0, torque: 4.0}}
  - {name: s3_N12, horizon: 12, tighten: [position], limits: {position: 1.1, velocity: 2.0, torque: 4.0}}
  - {name: s3_N15, horizon: 15, tighten: [position], limits: {position: 1.1, velocity: 2.0, torque: 4.0}}

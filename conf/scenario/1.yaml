# Table I, Scenario 1: comparison with the TDE-based controllers (Figs. 3-5, Table II)
name: "1"
description: "IMPC vs TDC vs TSMC; 2 rad, 2 rad/s, 4 N m"
controllers: [impc, tdc, tsmc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: []
limits: {position: 2.0, velocity: 2.0, torque: 4.0}

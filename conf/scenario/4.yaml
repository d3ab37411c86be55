# Table I, Scenario 4: tightened velocity constraint (Fig. 8)
name: "4"
description: "IMPC; 2 rad, 0.8 rad/s, 4 N m"
controllers: [impc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: [velocity]
limits: {position: 2.0, velocity: 0.8, torque: 4.0}

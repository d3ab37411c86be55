# Table I, Scenario 2: tightened input constraint (Fig. 6)
name: "2"
description: "IMPC; 2 rad, 2 rad/s, 2 N m"
controllers: [impc]
# a robot with its own limits (robot.limits): what this scenario tightens (impc_bench/sim/scenarios.py)
tighten: [torque]
limits: {position: 2.0, velocity: 2.0, torque: 2.0}

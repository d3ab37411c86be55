# Table I, Scenario 3: tightened position constraint; joint 3's reference leaves it (Fig. 7)
name: "3"
description: "IMPC; 1.1 rad, 2 rad/s, 4 N m"
controllers: [impc]
limits: {position: 1.1, velocity: 2.0, torque: 4.0}

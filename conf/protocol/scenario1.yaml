# The tracking protocol: Scenario 1 only, the paper's simulation timing (timing: ideal, the command acts at
# once) and failure rule (limit_rule: hardware: the torque at the 5 N m hardware limit on more than 1 % of
# steps), the same robots, controllers, budget and references as default.yaml. It was default.yaml until issue
# 28 moved that to the constrained scenarios and measured timing; results/benchmark_scenario1/ holds its results, made
# under the name default (the name enters only the studies' names, so `impc-bench benchmark --protocol
# scenario1` gives the same numbers).
name: scenario1
robots: [default, planar2, panda7]
controllers: [impc, tdc, tsmc, ctc]   # ctc: computed torque with the nominal model (not the paper's)
budget:
  trials: 250            # per robot and controller, the same for all
  startup_trials: 30
  seed: 0
objectives: [rms_error_mean_deg, rms_delta_u_mean]   # the mean over the training references
max_saturated_fraction: 0.01                          # the constraint (with no divergence, no run error)
pick: min_cost_J                                      # on the feasible training front: the lowest J (eq. 39)
train:
  duration: 5.0          # s per training reference (2 references: 10 s of simulated time per trial)
  sensing: {sensor.noise_counts: 0}
  references:
    - {family: cosine}                 # the paper's
    - {family: multisine, seed: 1}
test:
  duration: 10.0
  # every pick and front point is scored under each sensing level (encoder noise in counts)
  sensing:
    - {sensor.noise_counts: 0}
    - {sensor.noise_counts: 1}
  references:                          # disjoint from the training set; waypoints never seen in training
    - {family: multisine, seed: 11}
    - {family: multisine, seed: 12}
    - {family: multisine, seed: 13}
    - {family: waypoints, seed: 21}
    - {family: waypoints, seed: 22}
    - {family: waypoints, seed: 23}

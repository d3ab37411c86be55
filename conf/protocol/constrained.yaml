# The default protocol's successor (issue 28): the same robots, controllers, budget and references, with
# computation time that costs (timing: measured, the controller's CPU time per step), the scenario's input
# limit counted by the failure rule (limit_rule: scenario, infeasible above 1 % of steps) and the constrained
# Scenarios 3-5 beside Scenario 1 (every reference in each; limits from Table I on the paper's arm, derived from
# a robot's own limits elsewhere). Four scenarios make it about four times the default's cost (docs/benchmark.md);
# `impc-bench benchmark --protocol constrained`. default.yaml switches to these settings when its results are
# rerun with them.
name: constrained
robots: [default, planar2, panda7]
controllers: [impc, tdc, tsmc, ctc]
budget:
  trials: 250
  startup_trials: 30
  seed: 0
objectives: [rms_error_mean_deg, rms_delta_u_mean]
max_saturated_fraction: 0.01
pick: min_cost_J
timing: measured
limit_rule: scenario
scenarios: ['1', '3', '4', '5']
train:
  duration: 5.0
  sensing: {sensor.noise_counts: 0}
  references:
    - {family: cosine}
    - {family: multisine, seed: 1}
test:
  duration: 10.0
  sensing:
    - {sensor.noise_counts: 0}
    - {sensor.noise_counts: 1}
  references:
    - {family: multisine, seed: 11}
    - {family: multisine, seed: 12}
    - {family: multisine, seed: 13}
    - {family: waypoints, seed: 21}
    - {family: waypoints, seed: 22}
    - {family: waypoints, seed: 23}

# The benchmark protocol (impc-bench benchmark, impc_bench/study/protocol.py, docs/benchmark.md): tune every
# controller on every robot on the training references, rank the picks on held-out ones. Since issue 28: with
# computation time that costs (timing: measured, the controller's CPU time per step), the scenario's input limit
# counted by the failure rule (limit_rule: scenario, infeasible above 1 % of steps) and the constrained
# Scenarios 3-5 beside Scenario 1 (every reference tracked in each; limits from Table I on the paper's arm,
# derived from a robot's own limits elsewhere), so an MPC's constraint handling enters the ranking. Scenario 5's
# torque limit lies below what the cosine needs (Table I's design), so a controller that does not enforce it is
# infeasible here (the benchmark's note: lines, demand.csv); conf/protocol/scenario1.yaml ranks tracking alone.
# About four times the cost of scenario1.yaml (docs/speed.md).
name: default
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

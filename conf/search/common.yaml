# Equal-budget tuning (impc-bench tune, impc_bench/study/tuning.py, docs/tuning.md): what every
# controller's search shares, on every robot, so each gets the same budget, episodes, seed and
# objectives. Each controller's space is `space:` in conf/search/<controller>.yaml (or a plugin
# class's `search_space`).
trials: 250              # per (robot, controller) study
duration: 10.0           # s: Scenario 1 shortened to two reference periods; presets validated on 30 s
scenario: "1"
seed: 0                  # TPE's seed (worker i of a study: seed + i)
startup_trials: 30       # random trials before TPE models the fronts
# both minimised (impc_bench/study/objectives.py): mean RMS tracking error [deg], mean RMS torque
# increment [N m] (accuracy against smoothness: a Pareto front per controller)
objectives: [rms_error_mean_deg, rms_delta_u_mean]
# the constraint (infeasible trials teach the sampler): no divergence or run error, and the torque at
# the hardware limit on at most this fraction of steps
max_saturated_fraction: 0.01

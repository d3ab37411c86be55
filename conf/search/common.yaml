# @package _global_
# What every controller's search shares (conf/search/<controller>.yaml includes it), so that
# each controller is tuned with the same budget, episodes, seed and objectives:
#   python -m impc_bench search=tdc            # or tsmc, impc; scripts/tune.py runs all three
# Hydra's Optuna sweeper (hydra-optuna-sweeper, optuna 2.10), multi-objective TPE; trials run in
# parallel through the joblib launcher (hydra/launcher=submitit_slurm takes them to a cluster).
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
  - override /hydra/launcher: joblib

# The episode of every trial: Scenario 1 (the scenario group's default), shortened to two
# reference periods; the picked presets are validated on the full 30 s (scripts/tune.py).
duration: 10.0
seed: 0
# the two objectives, both minimised (impc_bench/study/objectives.py): mean RMS tracking error [deg]
# and mean RMS torque increment [N m]. Divergence, a run error, or the torque at the hardware
# limit on more than 1 % of steps make a trial fail (objectives.MAX_SATURATED_FRACTION).
objectives: [rms_error_mean_deg, rms_delta_u_mean]
output:
  plots: false
  progress: false

hydra:
  mode: MULTIRUN
  sweep:
    subdir: trial_${hydra.job.num}
  launcher:
    n_jobs: 2
  sweeper:
    direction: [minimize, minimize]
    n_trials: 250          # the same for every controller
    n_jobs: 2              # trials asked per batch (= parallel jobs)
    max_failure_rate: 1.0  # a failed trial is data (the sampler learns from it), never a stop
    storage: null
    study_name: null
    sampler:
      seed: 0
      n_startup_trials: 30  # random trials before TPE models the front
      multivariate: true

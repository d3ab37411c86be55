# impc-bench top-level config. Schema: impc_bench/config/schema.py (Config).
defaults:
  - base_config
  - scenario: "1"
  - controller: null      # controller=NAME runs NAME alone; unset runs the scenario's list
  - robot: default
  - reference: cosine     # trajectory family: cosine (the paper's), multisine, waypoints (reference.seed)
  - tuning: paper         # parameter preset of all controllers at once: paper (Section V-A) or tuned
  - timing: ideal         # when a command acts: ideal (at once), measured (after its CPU time), fixed
  - _self_
  # tuning=tuned on robot=R: R's tuned parameters (conf/presets/tuned_R.yaml, impc-bench tune); none for paper
  - optional presets: ${tuning}_${robot}

ts: 0.001                 # sampling (control) period [s]
horizon: 15               # IMPC prediction horizon N
duration: 30.0            # episode length [s]
seed: 0

hydra:
  job:
    chdir: false
  callbacks:
    sweep_report:
      _target_: impc_bench.callbacks.SweepReport
  run:
    # unique even for runs started in the same second: microseconds and the process id (docs/cli.md)
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}_${impc_pid:}_scenario${scenario.name}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}_${impc_pid:}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}

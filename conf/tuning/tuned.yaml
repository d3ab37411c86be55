# @package _global_
# tuning=tuned: every controller at its equal-budget tuned preset for the chosen robot; the
# parameters come from conf/presets/tuned_<robot>.yaml (written by impc-bench tune, docs/tuning.md),
# which conf/config.yaml's defaults list selects as `presets: ${tuning}_${robot}`.
preset: tuned

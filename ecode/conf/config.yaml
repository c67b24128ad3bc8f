# ecode run configuration. Every key, its type and its default are in ecode/config.py (RunConfig, and
# ecode/upn/config.py's PPOConfig for ppo); this file and the groups below only override them.
# Override any key on the command line, e.g.
#   python -m ecode.train env=acrobot scheduler=hyperband seed=3 budget.total_steps=500_000
defaults:
  - ecode_schema
  - env: cartpole
  - scheduler: ecode
  - ppo: ${env}          # conf/ppo/<env>.yaml: PPO settings suited to the env (override with ppo=default)
  - _self_

budget:
  total_steps: ${env.budget_steps}   # env steps for the whole search
final_policy: ${env.final_policy}    # which policy plays the final evaluation: the env's choice (conf/env/*.yaml)

hydra:
  job:
    chdir: false
    config:
      override_dirname:  # a run's directory names its other overrides, so runs of other settings never share one
        exclude_keys: ${ecode_settings_excluded:}  # ecode.config.SETTINGS_EXCLUDED
  run:
    # one directory per (env, scheduler, seed, other settings): running the same command again resumes it
    dir: ${ecode_run_dir:${resume},runs/${env.name}/${scheduler.name}/seed${seed}${ecode_suffix:${hydra.job.override_dirname}}}
  sweep:
    dir: multirun/${now:%Y%m%d-%H%M%S}
    subdir: ${env.name}_${scheduler.name}_seed${seed}${ecode_suffix:${hydra.job.override_dirname}}

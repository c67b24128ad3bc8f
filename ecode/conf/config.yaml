# ecode run configuration. Override any key on the command line, e.g.
#   python -m ecode.train env=acrobot scheduler=hyperband seed=3 budget.total_steps=500_000
defaults:
  - env: cartpole
  - scheduler: ecode
  - ppo: ${env}          # conf/ppo/<env>.yaml: PPO settings suited to the env (override with ppo=default)
  - _self_

seed: 0
budget:
  total_steps: ${env.budget_steps}   # env steps for the whole search (paper: 2_130_000)
final_eval_episodes: 10               # deterministic episodes of the best design for summary.json
final_policy: best                    # best: the policy as it was when the best trial ended (the paper's best design-policy pair) | last: the final policy
concurrent_trials: true              # shared UPN: train the trials of a rung together, one batched env
torch_threads: 1                      # small MLPs on few cores train fastest on one thread
progress: true                        # tqdm bar (env steps, trials)
logger: csv                           # TorchRL logger for per-trial metrics: csv | tensorboard | wandb | ""
render: false                         # at the end, record the best design under its policy (best_design.gif, designs.png)
resume: null                          # a run directory to continue (default: the run directory below, if it holds a checkpoint)

hydra:
  job:
    chdir: false
  run:
    # one directory per (env, scheduler, seed): running the same command again resumes it
    dir: ${ecode_run_dir:${resume},runs/${env.name}/${scheduler.name}/seed${seed}}
  sweep:
    dir: multirun/${now:%Y%m%d-%H%M%S}
    subdir: ${env.name}_${scheduler.name}_seed${seed}

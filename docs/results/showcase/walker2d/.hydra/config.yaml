env:
  name: walker2d
  budget_steps: 2130000
  backend: batched
  nthread: 1
  robot: null
  final_policy: latest
  kwargs: {}
scheduler:
  name: ecode
  policy_mode: shared
  search:
    _target_: ecode.schedulers.ECoDe
    max_resource: 27
    eta: 3
    rounding: li
ppo:
  num_envs: 64
  frames_per_batch: 2048
  min_steps_per_env: null
  epochs: 10
  minibatch_size: 256
  lr: 0.0003
  gamma: 0.99
  lmbda: 0.95
  clip_epsilon: 0.2
  entropy_coeff: 0.0
  critic_coeff: 0.5
  max_grad_norm: 0.5
  hidden_sizes:
  - 64
  - 64
  - 64
  normalize_observations: true
  init_scale: 1.0
  independent_scale: true
  distribution: normal
  orthogonal_init: true
  reward_scale: 0.1
  score: train
  score_episodes: 10
  eval_episodes: 10
  collector: auto
  compile: auto
  overlap: true
  overlap_refresh: true
  stagger: 0.0
seed: 0
budget:
  total_steps: ${env.budget_steps}
final_eval_episodes: 10
final_policy: ${env.final_policy}
concurrent_trials: true
torch_threads: 1
device: cpu
progress: false
logger: csv
render: false
resume: null
checkpoint_interval_s: 60.0

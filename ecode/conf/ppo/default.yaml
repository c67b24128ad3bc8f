# PPO settings of the UPN trainer (ecode.upn.PPOConfig).
num_envs: 256             # most env copies of the trial's design
frames_per_batch: 4096    # PPO batch target; each batch holds [frames_per_batch, 2*frames_per_batch)
min_steps_per_env: null     # fewer envs for short trials so episodes finish (null = the env's episode limit)
epochs: 4
minibatch_size: 2048
lr: 1.0e-3
gamma: 0.99
lmbda: 0.95
clip_epsilon: 0.2
entropy_coeff: 0.0
critic_coeff: 0.5
max_grad_norm: 0.5
hidden_sizes: [64, 64, 64]
init_scale: 1.0           # continuous actions: the TanhNormal's initial scale (std before the tanh)
score: train              # train: mean of the trial's last score_episodes episodes to end | train_started: of the last to start with room to finish | eval: deterministic episodes (counted in the budget)
score_episodes: 10
eval_episodes: 10
compile: false            # true | auto (shared UPN only): torch.compile the minibatch step; no gain on classic control
collector: auto           # auto: fast where the env allows, else torchrl | fast (ecode.upn.collector.FastCollector) | torchrl (torchrl.collectors.Collector)
overlap: false            # true: collect the next batch in a second process while this one updates (one update stale); needs a picklable env factory
overlap_refresh: false    # true (with overlap): the collector takes the running update's weights after each epoch (half an update stale on average)
stagger: 0.0              # fraction of sub-envs whose first episode is cut at a random age, so resets spread over the trial (cut episodes are not scored)

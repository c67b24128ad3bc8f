# Transform2Act-style (Yuan et al., ICLR 2022), skeleton fixed: a Gaussian design stage trained with
# PPO's clipped surrogate on the returns of the shared UPN; the result is its mean.
name: transform2act
policy_mode: shared
search:
  _target_: ecode.schedulers.Transform2ActDesign
  designs_per_round: 8       # design-stage actions per round, trained together (one group of sub-envs each)
  resource: 1                # resource units per design per round
  rounds: null               # null: about HyperBand's budget, 423 // (designs_per_round * resource)
  init_std: 0.5              # in the normalised box [-1, 1]; the mean starts at the box centre
  min_std: 0.05
  lr: 0.05
  ppo_epochs: 10
  clip_epsilon: 0.2
  max_resource: 27           # with eta, only sizes the default rounds
  eta: 3

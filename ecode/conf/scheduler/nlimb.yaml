# nLimb (Schaff et al., ICRA 2019): a Gaussian mixture over designs trained by policy gradient
# on the returns of the shared UPN, its components halved until one is left; the result is its mode.
name: nlimb
policy_mode: shared
search:
  _target_: ecode.schedulers.NLimb
  components: 4              # initial mixture components; the worse half is pruned rounds // (log2(components) + 1) rounds apart
  designs_per_round: 8       # designs drawn per round, trained together (one group of sub-envs each)
  resource: 1                # resource units per design per round
  rounds: null               # null: about HyperBand's budget, 423 // (designs_per_round * resource)
  init_std: 0.5              # in the normalised box [-1, 1]
  min_std: 0.05
  lr: 0.05
  max_resource: 27           # with eta, only sizes the default rounds
  eta: 3

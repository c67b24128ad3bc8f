# Coadaptation (Luck et al., CoRL 2020): train the shared UPN on one design, then choose the next,
# alternating the maximiser of the critic's V(s, θ) over start states (particle swarm) and a random design.
name: coadaptation
policy_mode: shared
search:
  _target_: ecode.schedulers.Coadaptation
  resource: 9                # resource units per design
  n_trials: null             # null: about HyperBand's budget, 423 // resource
  initial_random: 3          # random designs before the first optimised one
  particles: 32
  iterations: 30
  max_resource: 27           # with eta, only sizes the default n_trials
  eta: 3

# Coadaptation (Luck et al., CoRL 2020): train the shared UPN on one design, then choose the next,
# alternating the maximiser of the critic's V(s, θ) over start states (particle swarm) and a random design.
name: coadaptation
policy_mode: shared
search:
  _target_: ecode.schedulers.Coadaptation
  resource: 9                # resource units per design
  n_trials: null             # null: about HyperBand's budget, 423 // resource
  initial_random: 3          # random designs before the first optimised one
  # the design swarm of Coadaptation's own code (pyswarms' GlobalBestPSO on the critic averaged over 32 start states)
  particles: 700
  iterations: 250
  inertia: 0.9               # w
  cognitive: 0.5             # c1
  social: 0.3                # c2
  max_resource: 27           # with eta, only sizes the default n_trials
  eta: 3

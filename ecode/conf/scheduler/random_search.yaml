# RandomSearch: fresh uniform designs, each trained for max_resource units
# (n_trials defaults to HyperBand's total resource // max_resource).
name: random_search
policy_mode: per_design
search:
  _target_: ecode.schedulers.RandomSearch
  max_resource: 27
  eta: 3
  n_trials: null

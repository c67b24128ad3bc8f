# HyperBand (Li et al.): brackets F = F_max..0, an independent policy per design.
name: hyperband
policy_mode: per_design
search:
  _target_: ecode.schedulers.HyperBand
  max_resource: 27
  eta: 3
  rounding: li

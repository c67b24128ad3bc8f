# ECoDe: HyperBand brackets visited in reverse (F = 0..F_max) with one shared UPN.
name: ecode
policy_mode: shared          # shared | per_design
search:
  _target_: ecode.schedulers.ECoDe
  max_resource: 27
  eta: 3
  rounding: li               # li (paper Algorithm 1) | paper_table (paper Table 1)

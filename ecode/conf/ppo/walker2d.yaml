# PPO settings for walker2d.
defaults:
  - mujoco
  - _self_
# collect in a second process, refreshed epoch by epoch: ECoDe final return 4124.5 against sequential's 4017.7 over
# 3 seeds, 281.8 s of search against 383.4 alone (benchmarks/results/walker2d_refresh_vs_sequential.md)
overlap: true
overlap_refresh: true

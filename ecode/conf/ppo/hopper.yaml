# PPO settings for hopper.
defaults:
  - mujoco
  - _self_
stagger: 0.5   # cut half the sub-envs' first episodes at random ages: ECoDe final return 2390.8 against 1665.6 over 10 seeds (benchmarks/results/hopper_stagger_sequential.md); other envs not yet shown to gain
# collect in a second process, refreshed epoch by epoch: ECoDe final return 2571.0 against sequential's 2390.8 over
# 10 seeds; seed 7 back to back: 4.0-4.2 min against 4.9 (benchmarks/results/hopper_overlap_refresh.md); other envs not yet measured enough
overlap: true
overlap_refresh: true

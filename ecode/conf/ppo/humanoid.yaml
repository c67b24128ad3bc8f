# PPO settings for humanoid.
defaults:
  - mujoco
  - _self_
init_scale: 0.3   # less initial action noise learned faster (benchmarks/results/humanoid_init_scale.md)
# collect in a second process (one update stale; the refresh is not yet shown to help Humanoid:
# benchmarks/results/humanoid_overlap_refresh.md): seeds 0 and 1 scored 6088.8 and 2099.8 against sequential's 939.6
# and 740.8 (benchmarks/results/humanoid_overlap.md); every Humanoid result in humanoid_ecode.md ran with it
overlap: true

# PPO settings for hopper.
defaults:
  - mujoco
  - _self_
stagger: 0.5   # cut half the sub-envs' first episodes at random ages: ECoDe final return 2390.8 against 1665.6 over 10 seeds (benchmarks/results/hopper_stagger_sequential.md); other envs not yet shown to gain

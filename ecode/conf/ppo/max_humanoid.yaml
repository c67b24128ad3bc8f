# PPO settings for max_humanoid.
defaults:
  - mujoco
  - _self_
# The squashed Gaussian with a learned state-independent scale: on Humanoid's default design it learned more per
# env step, in a long check, than the same Gaussian with a state-dependent scale (the docs' results page has it).
distribution: tanh_normal
independent_scale: true
orthogonal_init: false

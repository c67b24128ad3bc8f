# PPO settings for max_humanoid.
defaults:
  - mujoco
  - _self_
# The squashed Gaussian with a state-dependent scale learns more per env step on the humanoids' fixed designs than
# the clipped Gaussian the other MuJoCo envs use (the docs' performance page has the comparison).
distribution: tanh_normal
independent_scale: false
orthogonal_init: false

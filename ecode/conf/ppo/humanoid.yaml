# PPO settings for humanoid. The docs' performance page gives the measurements behind them.
defaults:
  - mujoco
  - _self_
init_scale: 0.3   # less initial action noise: a 17-joint body falls at once under noise of scale 1
overlap: true     # collect the next batch in a second process while this one updates (one update stale)
# The squashed Gaussian with a state-dependent scale learns more per env step on the humanoids' fixed designs than
# the clipped Gaussian the other MuJoCo envs use (the docs' performance page has the comparison).
distribution: tanh_normal
independent_scale: false
orthogonal_init: false

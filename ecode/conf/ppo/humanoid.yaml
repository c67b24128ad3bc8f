# PPO settings for humanoid. The docs' performance page gives the measurements behind them.
defaults:
  - mujoco
  - _self_
init_scale: 0.3   # less initial action noise: a 17-joint body falls at once under noise of scale 1
overlap: true     # collect the next batch in a second process while this one updates (one update stale)
# The squashed Gaussian with a learned state-independent scale: on Humanoid's default design it learned more per
# env step, in a long check, than the same Gaussian with a state-dependent scale (the docs' results page has it).
distribution: tanh_normal
independent_scale: true
orthogonal_init: false

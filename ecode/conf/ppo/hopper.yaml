# PPO settings for hopper. The docs' performance page gives the measurements behind them.
defaults:
  - mujoco
  - _self_
stagger: 0.5           # cut half the sub-envs' first episodes at random ages, so that resets spread over the trial
overlap: true          # collect the next batch in a second process while this one updates
overlap_refresh: true  # ... taking the running update's weights epoch by epoch (half an update stale on average)

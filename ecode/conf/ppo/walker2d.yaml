# PPO settings for walker2d. The docs' performance page gives the measurements behind them.
defaults:
  - mujoco
  - _self_
overlap: true          # collect the next batch in a second process while this one updates
overlap_refresh: true  # ... taking the running update's weights epoch by epoch (half an update stale on average)

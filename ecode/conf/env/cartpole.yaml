# CartPole-v1 with a designable pole (gymnasium's half-length `length`, in [0.1, 3]).
# Reward per step exp(-((pole_length - reward_target) / reward_width)**2); shaped=false is CartPole-v1.
name: cartpole
budget_steps: 2_130_000
kwargs:
  reward_target: 1.425
  reward_width: 1.0
  shaped: true

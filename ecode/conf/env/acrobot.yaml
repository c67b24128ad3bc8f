# Acrobot-v1 with designable link lengths and masses (each in [0.1, 2]).
name: acrobot
budget_steps: 2_130_000
kwargs: {}

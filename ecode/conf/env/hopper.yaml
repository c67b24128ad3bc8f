# Hopper-v5 with designable leg (shin) and foot lengths, scale factors in [0.25, 4].
# Design space: ecode/envs/mujoco/robots/hopper.yaml.
name: hopper
budget_steps: 2_130_000
backend: gymnasium       # gymnasium (reference: gymnasium v5 env objects) | batched (native batched MuJoCo, same numbers)
kwargs: {}

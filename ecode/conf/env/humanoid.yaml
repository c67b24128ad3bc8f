# Humanoid-v5 with thigh, shin and foot of both legs as scale factors in [0.5, 1.5].
# Design space: ecode/envs/mujoco/robots/humanoid.yaml.
name: humanoid
budget_steps: 7_110_000
backend: gymnasium       # gymnasium (reference: gymnasium v5 env objects) | batched (native batched MuJoCo, same numbers)
kwargs: {}

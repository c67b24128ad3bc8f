# Ant-v5 with the 12 link extents (hip, upper, lower of each leg) in [0.1, 0.5].
# Design space: ecode/envs/mujoco/robots/ant.yaml.
name: ant
budget_steps: 2_840_000
backend: gymnasium       # gymnasium (reference: gymnasium v5 env objects) | batched (native batched MuJoCo, same numbers)
kwargs: {}

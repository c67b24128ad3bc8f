# Hopper-v5 with designable leg (shin) and foot lengths, scale factors in [0.25, 4].
# Design space: ecode/envs/mujoco/robots/hopper.yaml.
name: hopper
budget_steps: 2_130_000
backend: batched         # batched (native batched MuJoCo) | gymnasium (the reference: gymnasium v5 env objects); same numbers
nthread: 2               # backend=batched: threads stepping the physics (1 on a busy machine)
kwargs: {}

# Walker2d-v5 with 7 designable part lengths (torso; thigh, leg, foot of each side), scale factors in [0.8, 1.2].
# Design space: ecode/envs/mujoco/robots/walker2d.yaml.
name: walker2d
budget_steps: 2_130_000
final_policy: latest     # the best design's policy after its last trial: a trial scored on its noisy training episodes makes the best trial partly luck
backend: batched         # batched (native batched MuJoCo) | gymnasium (the reference: gymnasium v5 env objects), same numbers | warp (MuJoCo Warp on `device`, float32)
nthread: auto            # backend=batched: physics threads; auto: the cores this process may use (1 on a busy machine)
kwargs: {}

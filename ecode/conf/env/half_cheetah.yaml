# HalfCheetah-v5 (the Coadaptation paper's env) with its 6 leg-segment lengths (thigh, shin, foot of the back and
# front legs), scale factors in [0.25, 4]. Design space: ecode/envs/mujoco/robots/half_cheetah.yaml.
name: half_cheetah
budget_steps: 2_130_000
final_policy: latest     # the best design's policy after its last trial: a trial scored on its noisy training episodes makes the best trial partly luck
backend: batched         # batched (native batched MuJoCo) | gymnasium (the reference: gymnasium v5 env objects), same numbers | warp (MuJoCo Warp on `device`, float32)
nthread: auto            # backend=batched: physics threads; auto: the cores this process may use (1 on a busy machine)
kwargs: {}

"""Define a new robot's design space in YAML and search it with ECoDe.

The robot here is Hopper-v5 with a different design: the thigh and the leg
(shin), each 0.5x to 2x, and the foot radius. Its YAML is written next to this
script's output; copy and edit it for your own robot (``base_xml`` may be your
own MJCF file, relative to the YAML).

    python examples/custom_robot.py [--budget 300000] [--out runs/custom_robot]
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import torch

from ecode.envs import make_env
from ecode.envs.mujoco import register_robot
from ecode.schedulers import ECoDe, steps_per_unit
from ecode.upn import PPOConfig, PPOTrainer

ROBOT_YAML = """\
name: long_legged_hopper
description: Hopper-v5 with designable thigh and leg lengths and foot radius.
env_id: Hopper-v5             # the gymnasium env class whose rules (reward, termination) apply
base_xml: hopper.xml          # a gymnasium asset name, or your MJCF path relative to this file
root_body: torso
height_scaled:
  healthy_z_range: [0.7, .inf]
parameters:
  - {name: thigh_length, kind: length_scale, low: 0.5, high: 2.0, default: 1.0, geoms: [thigh_geom]}
  - {name: leg_length, kind: length_scale, low: 0.5, high: 2.0, default: 1.0, geoms: [leg_geom]}
  - {name: foot_radius, kind: radius_scale, low: 0.5, high: 2.0, default: 1.0, geoms: [foot_geom]}
"""


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=300_000)
    parser.add_argument("--max-resource", type=int, default=9)
    parser.add_argument("--frames-per-batch", type=int, default=1024)
    parser.add_argument("--out", default="runs/custom_robot")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # small MLPs gain little from more, and lose much on a busy machine (PPOTrainer warns)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robot_file = out / "long_legged_hopper.yaml"
    robot_file.write_text(ROBOT_YAML)
    robot = register_robot(robot_file, overwrite=True)  # now make_env("long_legged_hopper") builds it
    space = robot.design_space

    scheduler = ECoDe(space, max_resource=args.max_resource, eta=3, seed=0)
    cfg = PPOConfig(
        num_envs=8,
        frames_per_batch=args.frames_per_batch,
        minibatch_size=256,
        epochs=4,
        lr=3e-4,
        normalize_observations=True,
        reward_scale=0.1,
        min_steps_per_env=200,
    )
    trainer = PPOTrainer(functools.partial(make_env, robot.name, max_episode_steps=200), cfg, seed=0)
    spu = steps_per_unit(args.budget, scheduler.total_resource, scheduler.min_resource, trainer.min_trial_steps)
    while trials := scheduler.ask_rung():
        results = trainer.train_many([t.design for t in trials], trials[0].resource * spu)
        for trial, result in zip(trials, results):
            scheduler.tell(trial, result.score)
    best, score = scheduler.best()
    design = space.as_dict(best.design)
    print(f"best {robot.name} design {design} scored {score:.1f}")
    return design


if __name__ == "__main__":
    main()

"""ecode's parts in a plain TorchRL PPO loop: DesignConditioning and the UPN on any gymnasium env.

One universal policy is trained on Pendulum-v1 under two gravities (the design
θ = g, passed to gymnasium as a kwarg); ``DesignConditioning`` writes θ,
normalised, into each observation, and the UPN from ``make_upn`` reads
``[observation, design]``. Everything else is stock TorchRL: ``GymEnv``,
``Collector``, ``GAE``, ``ClipPPOLoss``.

    python examples/plain_torchrl_ppo.py [--env-id Pendulum-v1] [--frames 20000]
"""

from __future__ import annotations

import argparse

import torch
from torchrl.collectors import Collector
from torchrl.envs import DoubleToFloat, GymEnv, RewardSum, TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from ecode.envs import DesignConditioning, DesignSpace
from ecode.upn import make_upn


def make(env_id: str, space: DesignSpace, g: float) -> TransformedEnv:
    env = TransformedEnv(GymEnv(env_id, g=g), DoubleToFloat())
    env.append_transform(DesignConditioning(space, design=[g]))
    env.append_transform(RewardSum())
    return env


def main(argv=None) -> dict[float, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", default="Pendulum-v1")
    parser.add_argument("--frames", type=int, default=20_000, help="env steps per design")
    parser.add_argument("--frames-per-batch", type=int, default=1000)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # small MLPs gain little from more, and lose much on a busy machine
    torch.manual_seed(0)
    space = DesignSpace.from_dict({"g": {"low": 5.0, "high": 15.0, "default": 10.0}}, name="gravity")
    probe = make(args.env_id, space, 10.0)
    actor, critic = make_upn(probe.observation_spec, probe.action_spec)  # one UPN for every design
    advantage = GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=False)
    loss = ClipPPOLoss(
        actor,
        critic,
        clip_epsilon=0.2,
        entropy_bonus=False,
        critic_coeff=0.5,
        loss_critic_type="l2",
        normalize_advantage=True,
    )
    optimizer = torch.optim.Adam(loss.parameters(), lr=3e-4)
    returns = {}
    for g in (7.0, 12.0):  # warm-started from design to design, as ECoDe does
        env = make(args.env_id, space, g)
        collector = Collector(
            env,
            actor,
            frames_per_batch=args.frames_per_batch,
            total_frames=args.frames,
            auto_register_policy_transforms=False,
        )
        for batch in collector:
            with torch.no_grad():
                advantage(batch)
            flat = batch.reshape(-1)
            for _ in range(4):
                for index in torch.randperm(flat.numel()).split(250):
                    out = loss(flat[index])
                    optimizer.zero_grad()
                    (out["loss_objective"] + out["loss_critic"]).backward()
                    optimizer.step()
            finished = batch["next", "episode_reward"][batch["next", "done"]]
            if finished.numel():
                returns[g] = float(finished.mean())
        collector.shutdown()
        print(f"g={g}: mean return of the last batch's episodes {returns.get(g, float('nan')):.1f}")
    return returns


if __name__ == "__main__":
    main()

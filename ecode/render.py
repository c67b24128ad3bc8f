"""``python -m ecode.render <run dir>``: watch the best design act under its policy.

Writes into the run directory (or ``--out``):

* ``best_design.gif``: one deterministic episode of the best design under the
  policy of the best trial (``best_policy.pt``);
* ``designs.png``: the default design and the found design side by side, at
  their spawn pose.

MuJoCo robots are drawn by MuJoCo's offscreen renderer; on a machine without a
display it needs an OpenGL that works headless: EGL (``import ecode`` picks it
when there is no display and ``MUJOCO_GL`` is unset; Debian/Ubuntu: ``apt install libegl1 libgl1``, Mesa renders on
the CPU) or OSMesa (``MUJOCO_GL=osmesa``, ``apt install libosmesa6``). CartPole
and Acrobot are drawn with Pillow. A GIF needs only Pillow (a matplotlib
dependency); frames are 320x240.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from ecode.checkpoint import load_checkpoint
from ecode.envs import get_design_space, make_env
from ecode.envs.mujoco import register_robot
from ecode.upn import PPOConfig, make_upn

__all__ = ["load_best_policy", "main", "render_run"]
SIZE = (320, 240)


class _MujocoCamera:
    """Renders sub-env 0 of a MuJoCo design env, the camera tracking the robot's root body."""

    def __init__(self, base, distance: float | None = None):
        import mujoco

        self.base = base
        model = base.mj_model(0)
        self.renderer = mujoco.Renderer(model, SIZE[1], SIZE[0])
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = 1
        self.camera.distance = distance or 2.0 * model.stat.extent
        self.camera.elevation, self.camera.azimuth = -15.0, 90.0

    def __call__(self) -> np.ndarray:
        self.renderer.update_scene(self.base.mj_data(0), camera=self.camera)
        return self.renderer.render().copy()


def _draw_classic(env_name: str, base) -> np.ndarray:
    """A Pillow drawing of a CartPole or Acrobot state (sub-env 0)."""
    from PIL import Image, ImageDraw

    image = Image.new("RGB", SIZE, "white")
    draw = ImageDraw.Draw(image)
    w, h = SIZE
    state = base.state[0].tolist()
    design = base.design[0].tolist()
    if env_name == "cartpole":
        scale = w / 4.8  # the track is [-2.4, 2.4]
        x, theta = state[0], state[2]
        cx, cy = w / 2 + x * scale, h * 0.75
        draw.line([(0, cy + 10), (w, cy + 10)], fill="black")
        draw.rectangle([cx - 20, cy - 10, cx + 20, cy + 10], fill=(60, 60, 60))
        length = 2 * design[0] * scale * 0.5  # pole_length is half the pole
        draw.line(
            [(cx, cy), (cx + length * math.sin(theta), cy - length * math.cos(theta))], fill=(200, 120, 50), width=6
        )
    else:  # acrobot: two links hanging from the middle
        scale = h / (2.2 * (design[0] + design[1]))
        ox, oy = w / 2, h / 2
        a, b = state[0], state[0] + state[1]
        x1, y1 = ox + design[0] * scale * math.sin(a), oy + design[0] * scale * math.cos(a)
        x2, y2 = x1 + design[1] * scale * math.sin(b), y1 + design[1] * scale * math.cos(b)
        draw.line([(0, oy - scale * (design[0] + design[1])), (w, oy - scale * (design[0] + design[1]))], fill="gray")
        draw.line([(ox, oy), (x1, y1)], fill=(50, 90, 200), width=6)
        draw.line([(x1, y1), (x2, y2)], fill=(200, 120, 50), width=6)
    return np.asarray(image)


def _frame_source(env_name: str, env, distance: float | None = None):
    base = env.base_env
    if hasattr(base, "mj_model"):
        return _MujocoCamera(base, distance)
    return lambda: _draw_classic(env_name, base)


def _load_run(run_dir: Path) -> tuple[dict, dict, dict]:
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        raise ValueError(f"{run_dir} holds no summary.json: render a finished run")
    summary = json.loads(summary_path.read_text())
    config = load_checkpoint(run_dir / "checkpoint.pt")["config"]
    weights_path = run_dir / "best_policy.pt"
    if not weights_path.exists():
        raise ValueError(f"{run_dir} holds no best_policy.pt (written by runs of this ecode version)")
    return summary, config, torch.load(weights_path, weights_only=True)


def load_best_policy(run_dir: str | Path, num_envs: int = 1, seed: int = 0):
    """A finished run's best design as an env of ``num_envs`` sub-envs, and the actor of its best trial.

    Returns ``(summary, config, env, actor)``: the run's ``summary.json`` and config, the design-conditioned env
    of the best design and the actor loaded with ``best_policy.pt``.

    Examples:
        >>> summary, config, env, actor = load_best_policy("outputs/cartpole_ecode_seed0", num_envs=4)  # doctest: +SKIP
        >>> env.rollout(500, actor).shape  # doctest: +SKIP
    """
    summary, config, weights = _load_run(Path(run_dir))
    name = summary["env"]
    if config["env"].get("robot"):  # a user's robot YAML: known to this process once registered
        register_robot(config["env"]["robot"], name=name, overwrite=True)
    space = get_design_space(name)
    design = [summary["best_design"][p] for p in space.names]
    env = make_env(name, design=design, num_envs=num_envs, seed=seed, **dict(config["env"].get("kwargs") or {}))
    ppo = PPOConfig(**config["ppo"])
    actor, _ = make_upn(env.observation_spec, env.action_spec, **ppo.network_kwargs())
    actor.load_state_dict(weights["actor"])
    return summary, config, env, actor


def render_run(
    run_dir: str | Path, out_dir: str | Path | None = None, max_steps: int | None = None, every: int = 2
) -> tuple[Path, Path]:
    """Writes ``best_design.gif`` and ``designs.png`` for a finished run; returns their paths."""
    from PIL import Image

    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    summary, config, env, actor = load_best_policy(run_dir)
    name = summary["env"]
    space = get_design_space(name)
    design = [summary["best_design"][p] for p in space.names]
    kwargs = dict(config["env"].get("kwargs") or {})
    frame = _frame_source(name, env)
    steps = max_steps or int(env.base_env.max_episode_steps)
    td = env.reset()
    frames = [frame()]
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for t in range(steps):
            td = env.step(actor(td))
            done = bool(td["next", "done"].any())
            if t % every == 0 or done:
                frames.append(frame())
            if done:
                break
            td = td["next"]
    gif = out / "best_design.gif"
    images = [Image.fromarray(f) for f in frames]
    images[0].save(gif, save_all=True, append_images=images[1:], duration=40 * every, loop=0)
    still = Image.new("RGB", (2 * SIZE[0], SIZE[1]), "white")
    shown = [make_env(name, design=list(theta), num_envs=1, seed=0, **kwargs) for theta in (space.default, design)]
    models = [e.base_env.mj_model(0) for e in shown if hasattr(e.base_env, "mj_model")]
    distance = 2.0 * max(m.stat.extent for m in models) if models else None  # one scale for both
    for k, e in enumerate(shown):
        e.reset()
        still.paste(Image.fromarray(_frame_source(name, e, distance)()), (k * SIZE[0], 0))
    png = out / "designs.png"
    still.save(png)
    return gif, png


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m ecode.render", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("--out", help="directory for the GIF and PNG (default: the run directory)")
    parser.add_argument("--max-steps", type=int, help="episode steps to record (default: the episode limit)")
    args = parser.parse_args(argv)
    try:
        gif, png = render_run(args.run_dir, args.out, args.max_steps)
    except ValueError as error:
        print(f"ecode.render: error: {error}", file=sys.stderr)
        sys.exit(2)
    print(f"wrote {gif} and {png}")


if __name__ == "__main__":
    main()

"""``python -m ecode.render <run dir>``: watch the best design act under its policy.

Writes into the run directory (or ``--out``):

* ``best_design.gif``: one deterministic episode of the best design under the
  policy the run kept for it (``best_policy.pt``, see ``final_policy``);
* ``designs.png``: the default design and the found design side by side, at
  their spawn pose, each in a panel of its own under its title and above its
  parameter values.

MuJoCo robots are drawn by MuJoCo's offscreen renderer from a camera that
follows the robot (see :class:`MujocoCamera`); on a machine without a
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
import os
import sys
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from ecode import headless_gl
from ecode.checkpoint import load_checkpoint
from ecode.envs import get_design_space, make_env
from ecode.envs.mujoco import register_robot
from ecode.upn import PPOConfig, make_upn

__all__ = [
    "FILL",
    "FRAME_INTERVAL_S",
    "GIF_COLORS",
    "SIZE",
    "MujocoCamera",
    "camera_angles",
    "designs_image",
    "draw_classic",
    "fit_view",
    "format_value",
    "frame_source",
    "frame_stride",
    "gif_frames",
    "load_best_policy",
    "main",
    "render_run",
    "robot_spheres",
    "spawn_qpos",
]
#: width and height of a frame, in pixels
SIZE = (320, 240)
#: the share of the frame's height and width that the robot at spawn may fill (it fills it in one of the two),
#: leaving room for the limbs to swing out
FILL = 0.75
#: azimuth (degrees) of a side view: the camera looks along +y, so a robot walking along +x crosses the frame
#: from left to right
SIDE = 90.0
#: azimuth of the three-quarter view of robots that walk in the plane (Ant): from the side and in front, halfway
#: between the side and a diagonal, along which Ant's legs point, so that no leg points at the camera
THREE_QUARTER = 112.5
_THREE_QUARTER_CLASSES = ("AntEnv",)
_TITLE_HEIGHT, _LINE_HEIGHT = 22, 15


def camera_angles(env_id: str, model) -> tuple[float, float]:
    """The camera's azimuth and elevation (degrees) for a robot simulated by gymnasium's ``env_id``.

    A side view (:data:`SIDE`), or :data:`THREE_QUARTER` for Ant, whose legs hide each other from the side. The
    elevation is the one of gymnasium's ``DEFAULT_CAMERA_CONFIG`` for that env class, else that of MuJoCo's
    default free camera (the model's ``visual/global/elevation``), as gymnasium's own renderer would use.
    """
    from ecode.envs.mujoco.gym_env import gym_base_class

    base = gym_base_class(env_id)
    config = getattr(sys.modules.get(base.__module__), "DEFAULT_CAMERA_CONFIG", None) or {}
    elevation = float(config.get("elevation", model.vis.global_.elevation))
    three_quarter = any(cls.__name__ in _THREE_QUARTER_CLASSES for cls in base.__mro__)
    return (THREE_QUARTER if three_quarter else SIDE), elevation


def robot_spheres(model, data) -> tuple[np.ndarray, np.ndarray]:
    """Spheres whose union bounds the robot's geoms (all but the world body's, i.e. the floor) in ``data``'s pose:
    centres ``[K, 3]`` and radii ``[K]``.

    A sphere is itself; a capsule is its two end spheres (their hull is the capsule, so its extent along any
    direction is theirs); any other geom is the corners of its local bounding box, of radius 0. Tighter than the
    geoms' bounding boxes, whose corners stick out of round limbs and would frame the robot too loosely.
    """
    import mujoco

    geoms = np.flatnonzero(model.geom_bodyid != 0)
    if geoms.size == 0:  # a robot welded to the world: frame all the geoms but planes
        geoms = np.flatnonzero(model.geom_type != int(mujoco.mjtGeom.mjGEOM_PLANE))
    signs = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=float) * 2 - 1
    centers, radii = [], []
    for g in geoms:
        pos, rot, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        kind = model.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            centers.append(pos[None])
            radii.append([size[0]])
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axis = rot[:, 2] * size[1]
            centers.append(np.stack([pos - axis, pos + axis]))
            radii.append([size[0]] * 2)
        else:
            box = model.geom_aabb[g]  # local box: centre, half sizes
            centers.append(pos + (box[:3] + signs * box[3:]) @ rot.T)
            radii.append([0.0] * 8)
    return np.concatenate(centers), np.concatenate([np.asarray(r, dtype=float) for r in radii])


def _camera_axes(azimuth: float, elevation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo's free camera frame for these angles: forward, up and right unit vectors."""
    a, e = math.radians(azimuth), math.radians(elevation)
    forward = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    up = np.array([-math.sin(e) * math.cos(a), -math.sin(e) * math.sin(a), math.cos(e)])
    return forward, up, np.cross(forward, up)


def _fit_distance(rel, radii, forward, up, right, tan_v: float, tan_h: float, fill: float) -> float:
    """The smallest camera distance from the look-at point at which every sphere (centres ``rel`` to the look-at
    point, ``radii``) lies in the central ``fill`` of the frame, vertically and horizontally, under perspective (to
    first order in the radius): a point in front of the look-at point is nearer the camera and looks larger."""
    need = np.maximum((np.abs(rel @ up) + radii) / tan_v, (np.abs(rel @ right) + radii) / tan_h) / fill
    return float(max((need - rel @ forward).max(), 1e-3))


def fit_view(spheres, azimuth: float, elevation: float, fovy: float, aspect: float, fill: float = FILL):
    """The camera's look-at point and distance at which ``spheres`` (see :func:`robot_spheres`), seen at these angles
    in a frame of ``aspect`` (width / height), fill at most ``fill`` of its height and width, and exactly that of one.

    Starts at the centre of the spheres' bounding box and moves the look-at point across the view until their image
    is centred (seen from above, a robot's near end reaches lower in the frame than its far end reaches up), fitting
    the distance again after each move.
    """
    forward, up, right = _camera_axes(azimuth, elevation)
    centers, radii = np.asarray(spheres[0], dtype=float), np.asarray(spheres[1], dtype=float)
    lookat = ((centers - radii[:, None]).min(axis=0) + (centers + radii[:, None]).max(axis=0)) / 2
    tan_v = math.tan(math.radians(fovy) / 2)
    tan_h = tan_v * aspect
    for _ in range(4):
        rel = centers - lookat
        distance = _fit_distance(rel, radii, forward, up, right, tan_v, tan_h, fill)
        depth = distance + rel @ forward
        v, h = rel @ up, rel @ right
        shift_v = (((v + radii) / depth).max() + ((v - radii) / depth).min()) / 2
        shift_h = (((h + radii) / depth).max() + ((h - radii) / depth).min()) / 2
        lookat = lookat + (shift_v * up + shift_h * right) * distance
    distance = _fit_distance(centers - lookat, radii, forward, up, right, tan_v, tan_h, fill)
    return lookat, distance


def spawn_qpos(base, index: int = 0) -> np.ndarray:
    """Sub-env ``index``'s spawn pose (its design's ``init_qpos``, before reset noise) of a MuJoCo design env of
    either backend; the model's ``qpos0`` for an env that keeps none."""
    if hasattr(base, "init_qpos"):  # backend="batched"
        return np.asarray(base.init_qpos[index], dtype=np.float64)
    if hasattr(base, "gym_env"):  # backend="gymnasium"
        return np.asarray(base.gym_env(index).init_qpos, dtype=np.float64)
    return base.mj_model(index).qpos0.copy()


def check_gl_backend() -> None:
    """Raises RuntimeError where MuJoCo's renderer would abort the process: on Linux without a display, when
    MuJoCo was imported before ``ecode`` could set ``MUJOCO_GL`` (TorchRL imports it with ``torchrl.envs``) and
    so chose GLFW, which needs a window."""
    import mujoco.gl_context

    backend = getattr(mujoco.gl_context.GLContext, "__module__", "")
    if backend == "mujoco.glfw" and headless_gl(
        sys.platform, {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    ):
        raise RuntimeError(
            "MuJoCo was imported before ecode and chose GLFW, which needs a display: import ecode first, or set "
            "MUJOCO_GL=egl before Python starts"
        )


class MujocoCamera:
    """Renders sub-env ``index`` of a MuJoCo design env from a camera that follows the robot.

    The angles are :func:`camera_angles`. The look-at point and distance are :func:`fit_view` of the robot (its
    :func:`robot_spheres`) in its :func:`spawn_qpos` pose and in its model's ``qpos0`` together, so that the limbs
    stay in the frame as they stretch out, and so that a design with longer legs is filmed from farther
    away and fills the frame as the default does. The camera then moves with the robot's root body along the
    floor; it keeps its height, so a hop shows against a still floor, and rises only when the root body climbs
    out of the frame's margin.

    Examples:
        >>> from ecode.envs import make_env
        >>> camera = MujocoCamera(make_env("hopper").base_env)  # doctest: +SKIP
        >>> camera().shape  # doctest: +SKIP
        (240, 320, 3)
    """

    def __init__(self, base, index: int = 0, size: tuple[int, int] = SIZE):
        import mujoco

        check_gl_backend()
        self.base, self.index = base, index
        model = base.mj_model(index)
        self.renderer = mujoco.Renderer(model, size[1], size[0])
        self.root = model.body(base.robot.root_body).id
        spawn, neutral = mujoco.MjData(model), mujoco.MjData(model)
        spawn.qpos[:] = spawn_qpos(base, index)
        mujoco.mj_kinematics(model, spawn)
        mujoco.mj_kinematics(model, neutral)
        # the spawn pose and the model's neutral one (qpos0), where Ant's legs lie flat, as far as they can reach
        spheres = tuple(
            np.concatenate(pair) for pair in zip(robot_spheres(model, spawn), robot_spheres(model, neutral))
        )
        height = (spheres[0][:, 2] + spheres[1]).max() - (spheres[0][:, 2] - spheres[1]).min()
        self.root_at_spawn = spawn.xpos[self.root].copy()
        self.slack = height * (1 / FILL - 1) / 2  # how far the root may rise before the camera does
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = camera_angles(base.robot.env_id, model)
        self.center, self.camera.distance = fit_view(
            spheres, self.camera.azimuth, self.camera.elevation, model.vis.global_.fovy, size[0] / size[1]
        )
        self.camera.lookat[:] = self.center

    def __call__(self) -> np.ndarray:
        data = self.base.mj_data(self.index)
        shift = data.xpos[self.root] - self.root_at_spawn
        self.camera.lookat[:2] = self.center[:2] + shift[:2]
        self.camera.lookat[2] = self.center[2] + max(0.0, shift[2] - self.slack)
        self.renderer.update_scene(data, camera=self.camera)
        return self.renderer.render().copy()

    def close(self) -> None:
        """Frees the renderer's OpenGL context."""
        self.renderer.close()


def _draw_cartpole(draw, size, state, design) -> None:
    """The cart, tracked along its rail, with the pole fitted into the frame's height."""
    w, h = size
    ground, top, cart_w, cart_h = h * 0.85, h * 0.06, 40, 22
    pivot = ground - cart_h
    scale = (pivot - top) / (2 * design[0])  # pixels per metre: the whole pole (twice pole_length) fits
    limit = 2.4  # the track is [-limit, limit]
    half_view, margin = w / 2 / scale, 0.3
    if half_view >= limit + margin:
        view = 0.0
    else:  # follow the cart, never showing more than the margin past a track end
        view = min(max(state[0], -(limit + margin) + half_view), limit + margin - half_view)

    def px(x: float) -> float:
        return w / 2 + (x - view) * scale

    draw.line([(px(-limit), ground), (px(limit), ground)], fill=(90, 90, 90), width=2)
    for k in range(-4, 5):  # ticks every half metre, so the cart's motion shows while the view follows it
        draw.line([(px(k / 2), ground), (px(k / 2), ground + 5)], fill=(90, 90, 90))
    for end in (-limit, limit):
        draw.line([(px(end), ground - 14), (px(end), ground + 8)], fill=(160, 30, 30), width=3)
    cx, theta, length = px(state[0]), state[2], 2 * design[0] * scale
    draw.rectangle([cx - cart_w / 2, pivot, cx + cart_w / 2, ground], fill=(60, 60, 60))
    tip = (cx + length * math.sin(theta), pivot - length * math.cos(theta))
    draw.line([(cx, pivot), tip], fill=(200, 120, 50), width=8)
    draw.ellipse([cx - 4, pivot - 4, cx + 4, pivot + 4], fill=(40, 40, 140))


def _draw_acrobot(draw, size, state, design) -> None:
    """The two links hanging from the frame's centre, their reach fitted into the frame's height and each one's
    width growing with its mass."""
    w, h = size
    l1, l2, m1, m2 = design
    scale = h * 0.45 / (l1 + l2)
    ox, oy = w / 2, h / 2
    a, b = state[0], state[0] + state[1]
    x1, y1 = ox + l1 * scale * math.sin(a), oy + l1 * scale * math.cos(a)
    x2, y2 = x1 + l2 * scale * math.sin(b), y1 + l2 * scale * math.cos(b)
    reach = (l1 + l2) * scale
    draw.ellipse([ox - reach, oy - reach, ox + reach, oy + reach], outline=(225, 225, 225))
    draw.line([(ox, oy), (x1, y1)], fill=(50, 90, 200), width=round(4 + 4 * m1))
    draw.line([(x1, y1), (x2, y2)], fill=(200, 120, 50), width=round(4 + 4 * m2))
    for x, y in ((ox, oy), (x1, y1)):
        draw.ellipse([x - 4, y - 4, x + 4, y + 4], fill=(30, 30, 30))


def draw_classic(env_name: str, base, index: int = 0, size: tuple[int, int] = SIZE) -> np.ndarray:
    """A Pillow drawing ``[height, width, 3]`` of sub-env ``index`` of a CartPole or Acrobot design env.

    Examples:
        >>> from ecode.envs import make_env
        >>> env = make_env("cartpole", design=[1.5])
        >>> _ = env.reset()
        >>> draw_classic("cartpole", env.base_env).shape
        (240, 320, 3)
    """
    from PIL import Image, ImageDraw

    image = Image.new("RGB", size, "white")
    draw = ImageDraw.Draw(image)
    state, design = base.state[index].tolist(), base.design[index].tolist()
    (_draw_cartpole if env_name == "cartpole" else _draw_acrobot)(draw, size, state, design)
    return np.asarray(image)


#: simulated seconds between a GIF's frames, which it also shows each for, so that it plays in real time
FRAME_INTERVAL_S = 0.04


def frame_stride(base) -> int:
    """Env steps between a GIF's frames: those nearest :data:`FRAME_INTERVAL_S` of simulated time, at least one.

    Examples:
        >>> from ecode.envs import make_env
        >>> frame_stride(make_env("cartpole").base_env)  # tau = 0.02 s per step
        2
    """
    return max(1, round(FRAME_INTERVAL_S / _step_seconds(base)))


def _step_seconds(base) -> float:
    if hasattr(base, "control_dt"):
        return base.control_dt(0)
    return float(getattr(base, "tau", None) or base.dt)  # CartPole's and Acrobot's step lengths


def frame_source(env_name: str, env):
    """A function of no arguments that draws sub-env 0 of ``env`` (a design env, or a transformed one) as a
    ``[240, 320, 3]`` uint8 array: a :class:`MujocoCamera` for MuJoCo robots, else :func:`draw_classic`."""
    base = getattr(env, "base_env", env)
    if hasattr(base, "mj_model"):
        return MujocoCamera(base)
    return lambda: draw_classic(env_name, base)


def format_value(value: float) -> str:
    """A design parameter's value as a label shows it: two decimals, or three significant digits below 0.1.

    Examples:
        >>> format_value(1.0547846), format_value(0.25), format_value(0.0123456)
        ('1.05', '0.25', '0.0123')
    """
    return f"{value:.2f}" if abs(value) >= 0.1 or value == 0 else f"{value:.3g}"


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType: its fixed bitmap font
        return ImageFont.load_default()


def designs_image(env_name: str, designs: dict, env_kwargs: dict | None = None):
    """A Pillow image of ``designs`` (``{title: design}``, e.g. ``{"default": ..., "found": ...}``) side by side:
    each in a :data:`SIZE` panel of its own at its spawn pose, under its title and above its parameters' values
    (``name = value``). Values that differ from the first design's are drawn in blue. MuJoCo robots are filmed
    from one distance, the one that fits the largest design, so that their sizes compare; CartPole's and
    Acrobot's drawings each fit their own design.

    Examples:
        >>> image = designs_image("cartpole", {"default": [0.5], "found": [2.0]})
        >>> image.size
        (640, 283)
    """
    from PIL import Image, ImageDraw

    space = get_design_space(env_name)
    rows = [[float(v) for v in (d.tolist() if hasattr(d, "tolist") else d)] for d in designs.values()]
    width, height = SIZE[0] * len(rows), _TITLE_HEIGHT + SIZE[1] + _LINE_HEIGHT * space.dim + 6
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    title, text = _font(15), _font(12)
    envs = [make_env(env_name, design=row, num_envs=1, seed=0, **dict(env_kwargs or {})) for row in rows]
    frames = []
    for env in envs:
        env.reset()
        frames.append(frame_source(env_name, env))
    cameras = [f for f in frames if isinstance(f, MujocoCamera)]
    if cameras:  # one scale for all panels, the one that fits the largest design, so that their sizes compare
        shared = max(c.camera.distance for c in cameras)
        for c in cameras:
            c.camera.distance = shared
    for k, (name, row, frame, env) in enumerate(zip(designs, rows, frames, envs)):
        left = k * SIZE[0]
        image.paste(Image.fromarray(frame()), (left, _TITLE_HEIGHT))
        if hasattr(frame, "close"):
            frame.close()
        env.close()
        draw.text((left + (SIZE[0] - draw.textlength(name, font=title)) / 2, 3), name, fill="black", font=title)
        for i, (param, value) in enumerate(zip(space.names, row)):
            changed = format_value(value) != format_value(rows[0][i])
            y = _TITLE_HEIGHT + SIZE[1] + 3 + i * _LINE_HEIGHT
            label = f"{param} = {format_value(value)}"
            draw.text((left + 8, y), label, fill=(20, 60, 200) if changed else "black", font=text)
        if k:
            draw.line([(left, 0), (left, height)], fill=(150, 150, 150))
    return image


def _run_config(run_dir: Path) -> dict:
    """The run's config: from its checkpoint, or from the config Hydra saved beside it (a run kept without its
    checkpoint, such as the docs' example run, still renders)."""
    if (run_dir / "checkpoint.pt").exists():
        return load_checkpoint(run_dir / "checkpoint.pt")["config"]
    hydra_config = run_dir / ".hydra" / "config.yaml"
    if not hydra_config.exists():
        raise ValueError(f"{run_dir} holds neither checkpoint.pt nor .hydra/config.yaml: its config is unknown")
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(hydra_config), resolve=True)


def _load_run(run_dir: Path) -> tuple[dict, dict, dict]:
    summary_path = run_dir / "summary.json"
    if not summary_path.exists():
        raise ValueError(f"{run_dir} holds no summary.json: render a finished run")
    summary = json.loads(summary_path.read_text())
    config = _run_config(run_dir)
    weights_path = run_dir / "best_policy.pt"
    if not weights_path.exists():
        raise ValueError(f"{run_dir} holds no best_policy.pt (written by runs of this ecode version)")
    return summary, config, torch.load(weights_path, weights_only=True, map_location="cpu")


def load_best_policy(run_dir: str | Path, num_envs: int = 1, seed: int = 0):
    """A finished run's best design as an env of ``num_envs`` sub-envs, and the actor the run kept for it.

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


#: colours of a GIF's one palette
GIF_COLORS = 64


def gif_frames(frames: list[np.ndarray], colors: int = GIF_COLORS) -> list:
    """Pillow images of ``frames`` on one palette of ``colors``, taken from a sample of them, without dithering:
    dithered pixels change from frame to frame, so they would make the GIF several times larger."""
    from PIL import Image

    sample = np.concatenate(frames[:: max(1, len(frames) // 8)], axis=0)
    palette = Image.fromarray(sample).quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    return [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]


def render_run(
    run_dir: str | Path, out_dir: str | Path | None = None, max_steps: int | None = None, every: int | None = None
) -> tuple[Path, Path]:
    """Writes ``best_design.gif`` and ``designs.png`` for a finished run; returns their paths.

    The GIF keeps a frame every ``every`` env steps (default :func:`frame_stride`) and shows each for as long as
    those steps take in simulated time, so that it plays in real time.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    summary, config, env, actor = load_best_policy(run_dir)
    name = summary["env"]
    space = get_design_space(name)
    design = [summary["best_design"][p] for p in space.names]
    frame = frame_source(name, env)
    every = every or frame_stride(env.base_env)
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
    if hasattr(frame, "close"):
        frame.close()
    gif = out / "best_design.gif"
    images = gif_frames(frames)
    duration_ms = round(1000 * every * _step_seconds(env.base_env))
    images[0].save(gif, save_all=True, append_images=images[1:], duration=duration_ms, loop=0, optimize=True)
    kwargs = dict(config["env"].get("kwargs") or {})
    png = out / "designs.png"
    designs_image(name, {"default": list(space.default), "found": design}, kwargs).save(png)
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

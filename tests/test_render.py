"""`python -m ecode.render` and `render=true` draw the best design under its policy."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from ecode.render import GIF_COLORS, SIZE, MujocoCamera, camera_angles, designs_image, draw_classic, render_run
from tests.cli import ROOT, TINY, cli


def _frames(path) -> int:
    with Image.open(path) as gif:
        return gif.n_frames


@pytest.mark.parametrize("env", ["cartpole", "hopper"])
def test_render_option_at_the_end_of_a_run(tmp_path, env):
    out = cli(f"env={env}", f"hydra.run.dir={tmp_path}", *TINY, "render=true")
    assert out.returncode == 0, out.stderr
    assert _frames(tmp_path / "best_design.gif") > 2
    with Image.open(tmp_path / "designs.png") as still:
        assert still.size[0] == 2 * SIZE[0] and still.size[1] > SIZE[1]  # two panels above their labels


def test_render_command_draws_a_mujoco_robot(tmp_path):
    assert cli("env=hopper", f"hydra.run.dir={tmp_path}", *TINY).returncode == 0
    done = subprocess.run(
        [sys.executable, "-m", "ecode.render", str(tmp_path), "--max-steps", "6", "--out", str(tmp_path / "video")],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert 2 <= _frames(tmp_path / "video" / "best_design.gif") <= 5
    with Image.open(tmp_path / "video" / "best_design.gif") as gif:
        # a frame every 5 Hopper steps of 8 ms, each shown for the 40 ms they take: real time
        assert gif.info["duration"] == 40 and len(gif.getpalette()) <= 3 * GIF_COLORS
    with Image.open(tmp_path / "video" / "designs.png") as still:
        pixels = still.convert("L").getextrema()
        assert pixels[0] < pixels[1]  # not a blank image
    # a run kept without its checkpoint (as the docs' example run is) renders from the config Hydra saved
    (tmp_path / "checkpoint.pt").unlink()
    gif_path, _ = render_run(tmp_path, tmp_path / "again", max_steps=6)
    assert _frames(gif_path) == _frames(tmp_path / "video" / "best_design.gif")


def test_render_of_an_unfinished_run_is_a_one_line_error(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "ecode.render", str(tmp_path)], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 2
    assert done.stderr.strip() == f"ecode.render: error: {tmp_path} holds no summary.json: render a finished run"


def test_load_best_policy_gives_the_best_design_and_its_policy(tmp_path):
    import json

    import torch

    from ecode.render import load_best_policy

    assert cli("env=cartpole", f"hydra.run.dir={tmp_path}", *TINY).returncode == 0
    summary, config, env, actor = load_best_policy(tmp_path, num_envs=3, seed=1)
    assert summary == json.loads((tmp_path / "summary.json").read_text())
    assert config["env"]["name"] == "cartpole"
    assert env.batch_size == torch.Size([3])
    assert env.base_env.design[:, 0].tolist() == pytest.approx([summary["best_design"]["pole_length"]] * 3)
    saved = torch.load(tmp_path / "best_policy.pt", weights_only=True)["actor"]
    assert all(torch.equal(value, saved[name]) for name, value in actor.state_dict().items())
    assert env.rollout(5, actor)["action"].shape[:2] == (3, 5)


def _robot_mask(camera: MujocoCamera) -> tuple[np.ndarray, np.ndarray]:
    """What the camera sees, as pixels of the robot (geoms of any body but the world's) and the geom id of each."""
    import mujoco

    model = camera.base.mj_model(camera.index)
    camera.renderer.enable_segmentation_rendering()
    seg = camera()
    camera.renderer.disable_segmentation_rendering()
    ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
    robot = (ids >= 0) & (model.geom_bodyid[np.clip(ids, 0, None)] != 0)
    return robot, ids


def _assert_framed(robot: np.ndarray, min_height: float = 0.6) -> None:
    """The robot is large (its pixels span ``min_height`` of the frame's height) and not cut off by a border."""
    rows, cols = np.flatnonzero(robot.any(axis=1)), np.flatnonzero(robot.any(axis=0))
    assert rows.size, "the robot is not in the frame"
    assert (rows[-1] - rows[0] + 1) / robot.shape[0] >= min_height, (rows[0], rows[-1])
    assert rows[0] > 0 and rows[-1] < robot.shape[0] - 1 and cols[0] > 0 and cols[-1] < robot.shape[1] - 1


@pytest.mark.parametrize(
    ("robot", "design"),
    [
        ("hopper", None),
        ("hopper", [4.0, 4.0]),
        ("hopper", [0.25, 0.25]),
        ("walker2d", None),
        ("walker2d", [1.2] * 7),
        ("ant", None),
        ("humanoid", None),
    ],
)
def test_camera_sees_the_robot_large_from_the_side(robot, design):
    from ecode.envs import make_env

    env = make_env(robot, design=design, num_envs=1, seed=0)
    env.reset()
    base = env.base_env
    camera = MujocoCamera(base)
    try:
        mask, ids = _robot_mask(camera)
        _assert_framed(mask, min_height=0.6 if robot != "ant" else 0.4)  # Ant is flat: its width fills the frame
        if robot in ("hopper", "walker2d") and (design is None or min(design) >= 1):  # a foot long enough
            # from the side the foot, a capsule along x, is much wider than thick; from the front, a disc
            foot = ids == base.mj_model(0).geom("foot_geom").id
            rows, cols = np.flatnonzero(foot.any(axis=1)), np.flatnonzero(foot.any(axis=0))
            assert cols.size > 2 * rows.size
    finally:
        camera.close()
        env.close()


def test_camera_follows_the_robot_along_the_floor():
    import mujoco

    from ecode.envs import make_env

    env = make_env("walker2d", num_envs=1, seed=0)
    env.reset()
    base = env.base_env
    camera = MujocoCamera(base)
    try:
        model, data = base.mj_model(0), base.mj_data(0)
        data.qpos[0] += 5.0  # the walker, five metres further along x: out of a still camera's view
        mujoco.mj_forward(model, data)
        robot, _ = _robot_mask(camera)
        _assert_framed(robot)
        assert abs(np.flatnonzero(robot.any(axis=0)).mean() - SIZE[0] / 2) < SIZE[0] / 8  # still in the middle
    finally:
        camera.close()
        env.close()


def test_camera_angles_are_gymnasiums_elevation_from_the_side():
    from ecode.envs import make_env

    model = make_env("ant", num_envs=1).base_env.mj_model(0)
    assert camera_angles("Hopper-v5", model) == (90.0, -20.0)
    assert camera_angles("Walker2d-v5", model) == (90.0, -20.0)
    assert camera_angles("Humanoid-v5", model) == (90.0, -20.0)
    azimuth, elevation = camera_angles("Ant-v5", model)
    assert 90.0 < azimuth < 135.0 and elevation == model.vis.global_.elevation  # three-quarter, from above


def _coloured(pixels: np.ndarray) -> np.ndarray:
    """Pixels of a saturated colour (the robots' orange-brown, the poles' orange and blue), which neither the
    greyish floor and sky nor a white background has."""
    rgb = pixels.astype(int)
    return rgb.max(axis=-1) - rgb.min(axis=-1) > 70


@pytest.mark.parametrize(("env", "found"), [("hopper", [3.0, 0.5]), ("cartpole", [3.0]), ("acrobot", [1.5, 0.4, 1, 1])])
def test_designs_image_has_two_labelled_panels(env, found):
    from ecode.envs import get_design_space

    space = get_design_space(env)
    image = np.asarray(designs_image(env, {"default": space.default, "found": found}).convert("RGB"))
    height, width = image.shape[:2]
    assert width == 2 * SIZE[0] and height > SIZE[1] + 20 + 12 * space.dim
    spans = []
    for k in range(2):
        panel = image[:, k * SIZE[0] : (k + 1) * SIZE[0]]
        title, picture, labels = panel[:20], panel[22 : 22 + SIZE[1]], panel[22 + SIZE[1] :]
        assert (title.min(axis=-1) < 100).any() and (labels.min(axis=-1) < 100).any()  # text above and below
        rows = np.flatnonzero(_coloured(picture).any(axis=1))
        assert rows.size
        spans.append((rows[-1] - rows[0]) / SIZE[1])
    large = 0.6 if env != "acrobot" else 0.4
    if env == "hopper":  # one scale for both: the 3x-legged hopper fills its panel, the default is smaller
        assert spans[1] > large and 0.2 < spans[0] < 0.8 * spans[1]
    else:  # drawings fitted to each design
        assert min(spans) > large


@pytest.mark.parametrize("pole_length", [0.1, 0.5, 3.0])
def test_cartpole_pole_is_drawn_large_whatever_its_length(pole_length):
    from ecode.envs import make_env

    env = make_env("cartpole", design=[pole_length], num_envs=1, seed=0)
    env.reset()
    rows = np.flatnonzero(_coloured(draw_classic("cartpole", env.base_env)).any(axis=1))
    assert rows[0] > 0 and (rows[-1] - rows[0]) / SIZE[1] > 0.6


def test_mujoco_imported_before_ecode_without_a_display_is_a_clear_error_not_an_abort():
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    probe = "import torchrl.envs\nfrom ecode.render import check_gl_backend\ncheck_gl_backend()"
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True)
    if sys.platform.startswith("linux"):
        assert out.returncode == 1 and "import ecode first, or set MUJOCO_GL=egl" in out.stderr
    else:
        assert out.returncode == 0, out.stderr

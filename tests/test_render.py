"""`python -m ecode.render` and `render=true` draw the best design under its policy."""

import subprocess
import sys

import pytest
from PIL import Image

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
        assert still.size == (640, 240)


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
    with Image.open(tmp_path / "video" / "designs.png") as still:
        pixels = still.convert("L").getextrema()
        assert pixels[0] < pixels[1]  # not a blank image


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

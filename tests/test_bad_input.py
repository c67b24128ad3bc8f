"""Bad input gets one line that names the bad value and what is allowed; the CLI exits with 2, no traceback."""

import pytest

from ecode.envs import DesignSpace, make_env
from ecode.envs.mujoco import load_robot
from ecode.schedulers import ECoDe, HyperBand
from tests.cli import ROOT, TINY, cli, cli_process


def assert_one_line_error(out, *fragments):
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ecode: error: "), out.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.mark.parametrize(
    "overrides,fragments",
    [
        (["env=foo"], ["env=foo is unknown", "choose from acrobot, ant, ant_broken, cartpole, half_cheetah, hopper"]),
        (["-m", "env=cartpole,hopperr"], ["env=hopperr is unknown", "walker2d"]),
        (
            ["scheduler=bar"],
            [
                "scheduler=bar is unknown",
                "choose from coadaptation, ecode, hyperband, nlimb, random_search, transform2act",
            ],
        ),
        (["scheduler.search.eta=1"], ["eta=1 is invalid", ">= 2"]),
        (["scheduler.search.max_resource=0"], ["max_resource=0 is invalid", ">= 1"]),
        (["budget.total_steps=10"], ["budget.total_steps=10 is too small", "the minimum is budget.total_steps="]),
        (["ppo.num_envs=0"], ["ppo.num_envs=0 is invalid", ">= 1"]),
        (["ppo.num_envs=-2"], ["ppo.num_envs=-2 is invalid", ">= 1"]),
        (["ppo.collector=slow"], ["ppo.collector='slow' is invalid", "auto, fast, torchrl"]),
        (["env=robot"], ["env=robot needs env.robot=<path of a robot YAML>"]),
        (["env=robot", "env.robot=/no/such.yaml"], ["/no/such.yaml"]),
        (["logger=foo"], ["logger=foo is unknown", "csv, tensorboard, wandb, mlflow"]),
        (["final_policy=first"], ["final_policy='first' is invalid", "best, latest, last"]),
        (["checkpoint_interval_s=-1"], ["checkpoint_interval_s=-1.0 is invalid", "seconds >= 0"]),
        (["seed=-1"], ["seed=-1 is invalid", "[0, 2**32 - 1]"]),
        (["seed=4294967296"], ["seed=4294967296 is invalid", "[0, 2**32 - 1]"]),
        (["torch_threads=0"], ["torch_threads=0 is invalid", ">= 1"]),
        (["final_eval_episodes=0"], ["final_eval_episodes=0 is invalid", ">= 1"]),
        (["resume=/nonexistent/run"], ["resume=/nonexistent/run is invalid", "checkpoint.pt"]),
        (["device=tpu"], ["device='tpu' is invalid", "cpu, cuda or cuda:N"]),
        (["device=cuda:99"], ["device='cuda:99' is invalid", "CUDA device(s)", "use device=cpu"]),
        (["env=hopper", "env.backend=jax"], ["backend='jax' is invalid", "gymnasium, batched, warp"]),
    ],
)
def test_cli_bad_input(tmp_path, overrides, fragments):
    out = cli(f"hydra.run.dir={tmp_path}", *TINY, *overrides)
    assert_one_line_error(out, *fragments)


@pytest.mark.parametrize(
    "overrides,fragments",
    [
        (["env=foo"], ["env=foo is unknown"]),  # refused before Hydra starts
        (["budget.total_steps=10"], ["budget.total_steps=10 is too small"]),  # refused inside the Hydra job
    ],
)
def test_the_command_in_a_shell_prints_one_line_and_exits_2(tmp_path, overrides, fragments):
    out = cli_process(f"hydra.run.dir={tmp_path}", *TINY, *overrides)
    assert_one_line_error(out, *fragments)


def test_cli_refuses_to_resume_a_run_of_another_config(tmp_path):
    assert cli(f"hydra.run.dir={tmp_path}", *TINY).returncode == 0
    out = cli(f"hydra.run.dir={tmp_path}", *TINY, "seed=4", "ppo.lr=0.01")
    assert_one_line_error(out, "different config", "ppo.lr: 0.001 -> 0.01", "seed: 0 -> 4", "hydra.run.dir")


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: make_env("cartpole", design=[9.0]), r"'pole_length' = 9.0 is outside \[0.1, 3.0\]"),
        (lambda: make_env("hopper", design=[1.0]), r"design has 1 values but space 'hopper' expects 2"),
        (lambda: make_env("cartpole", num_envs=0), r"num_envs=0 is invalid: must be an integer >= 1"),
        (lambda: make_env("nope"), r"unknown env 'nope': choose from acrobot"),
        (lambda: HyperBand({"a": (0.0, 1.0)}, max_resource=9, eta=1), r"eta=1 is invalid"),
        (lambda: ECoDe({"a": (0.0, 1.0)}, max_resource=0), r"max_resource=0 is invalid"),
        (lambda: DesignSpace.from_dict({"a": {"low": 2, "high": 1}}), r"'a': low 2.0 must be smaller than high 1.0"),
        (lambda: DesignSpace.from_dict({"a": {"low": 0, "high": 1, "default": 3}}), r"'a': default 3.0 is outside"),
    ],
)
def test_python_api_bad_input(call, message):
    with pytest.raises(ValueError, match=message) as info:
        call()
    assert "\n" not in str(info.value)


def test_a_robot_file_with_an_empty_box_is_refused(tmp_path):
    text = (ROOT / "ecode" / "envs" / "mujoco" / "robots" / "hopper.yaml").read_text()
    bad = tmp_path / "hopper_bad.yaml"
    bad.write_text(
        text.replace(
            "low: 0.25, high: 4.0, default: 1.0, geoms: [leg_geom]",
            "low: 4.0, high: 0.25, default: 1.0, geoms: [leg_geom]",
        )
    )
    with pytest.raises(ValueError, match="'leg_length': low 4.0 must be smaller than high 0.25"):
        load_robot(bad)


def test_a_logger_whose_package_is_missing_names_the_extra(tmp_path, monkeypatch):
    import importlib.util

    from ecode import runner

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "tensorboard" else real(name, *a))
    with pytest.raises(
        ValueError, match=r"logger=tensorboard needs the tensorboard package: pip install -e '\.\[tensorboard\]'"
    ):
        runner.make_logger("tensorboard", tmp_path)

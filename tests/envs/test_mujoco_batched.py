"""backend="batched" (BatchedMujocoEnv) against the gymnasium backend, the reference."""

import numpy as np
import pytest
import torch
import yaml
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from ecode.envs import (
    BatchedMujocoEnv,
    DesignFailure,
    MujocoDesignEnv,
    get_design_space,
    make_env,
    register_robot,
)
from ecode.envs.mujoco import BUNDLED_ROBOTS
from ecode.envs.mujoco import robot as robot_module
from ecode.envs.mujoco.batched import supports_env_id
from ecode.envs.mujoco.robot import ROBOTS_DIR
from ecode.envs.registry import ENVS, make_robot_env

ROBOTS = sorted(BUNDLED_ROBOTS)


def step(env, action):
    action = torch.as_tensor(action, dtype=torch.float32).reshape(*env.batch_size, -1)
    return env.step(TensorDict({"action": action}, batch_size=env.batch_size))["next"]


def pair(name, **kwargs):
    """The same env with both backends."""
    return make_env(name, backend="gymnasium", **kwargs), make_env(name, backend="batched", **kwargs)


def copy_state(ref, env):
    """Puts the gymnasium backend's physics state into the batched one."""
    ref, env = ref.base_env, env.base_env
    for i in range(ref.num_envs):
        env.set_physics_state(ref.mj_data(i).qpos.copy(), ref.mj_data(i).qvel.copy(), env_ids=[i])


def assert_same_steps(ref, env, steps, seed=0):
    """Steps both with the same random actions; obs, reward, terminated, truncated agree."""
    rng = np.random.default_rng(seed)
    low, high = ref.action_spec.space.low.numpy(), ref.action_spec.space.high.numpy()
    for t in range(steps):
        action = rng.uniform(low, high).astype(np.float32)
        a, b = step(ref, action), step(env, action)
        msg = f"step {t}"
        np.testing.assert_allclose(
            b["observation"].numpy(), a["observation"].numpy(), atol=1e-5, rtol=1e-6, err_msg=msg
        )
        np.testing.assert_allclose(b["reward"].numpy(), a["reward"].numpy(), atol=1e-5, rtol=1e-6, err_msg=msg)
        for key in ("terminated", "truncated", "done"):
            assert torch.equal(a[key], b[key]), f"{key} at {msg}"
    return a


@pytest.mark.parametrize("name", ROBOTS)
def test_matches_gymnasium_backend(name):
    """Default design and two random designs, one batch; 50 steps from the same states."""
    space = get_design_space(name)
    default = torch.tensor(space.default, dtype=torch.float64)[None]
    designs = torch.cat([default, space.sample(2, generator=torch.Generator().manual_seed(1)).double()])
    ref, env = pair(name, design=designs, num_envs=3, seed=7)
    assert isinstance(env.base_env, BatchedMujocoEnv) and isinstance(ref.base_env, MujocoDesignEnv)
    assert env.observation_spec == ref.observation_spec and env.action_spec == ref.action_spec
    a, b = ref.reset(), env.reset()
    # the same seeded reset noise around the same spawn poses
    np.testing.assert_allclose(b["observation"].numpy(), a["observation"].numpy(), atol=1e-6)
    copy_state(ref, env)
    out = assert_same_steps(ref, env, 50)
    assert torch.isfinite(out["observation"]).all()
    torch.testing.assert_close(env.base_env.design, ref.base_env.design)


@pytest.mark.parametrize("name", ["hopper", "humanoid"])
def test_thread_pool_matches_gymnasium_backend(name):
    space = get_design_space(name)
    designs = space.sample(5, generator=torch.Generator().manual_seed(2))
    ref, env = (
        make_env(name, backend="gymnasium", design=designs, num_envs=5, seed=4),
        make_env(name, design=designs, num_envs=5, seed=4, backend="batched", nthread=2),
    )
    assert env.base_env.nthread == 2
    a, b = ref.reset(), env.reset()
    torch.testing.assert_close(b["observation"], a["observation"], atol=1e-6, rtol=0)
    assert_same_steps(ref, env, 20)
    # a blow-up in a sub-env, whichever thread stepped it, names its sub-env
    env.base_env.mj_data(4).qvel[:] = np.nan
    with pytest.warns(RuntimeWarning, match="MuJoCo"):
        with pytest.raises(DesignFailure, match="sub-env 4 at step 21") as info:
            step(env, torch.zeros(5, env.action_spec.shape[-1]))
    assert info.value.sub_env == 4
    env.close()


def test_threads_share_out_each_sub_env_once():
    from concurrent.futures import ThreadPoolExecutor

    from ecode.envs.mujoco.batched import SharedIds

    ids = SharedIds(20_000)
    with ThreadPoolExecutor(4) as pool:
        parts = list(pool.map(list, [ids] * 4))
    drawn = sorted(i for part in parts for i in part)
    assert drawn == list(range(20_000))
    assert next(ids, None) is None


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("hopper", {"exclude_current_positions_from_observation": False, "ctrl_cost_weight": 0.1, "frame_skip": 2}),
        ("ant", {"include_cfrc_ext_in_observation": False, "contact_cost_weight": 1e-2, "main_body": "torso"}),
        (
            "humanoid",
            {
                "include_cinert_in_observation": False,
                "include_qfrc_actuator_in_observation": False,
                "terminate_when_unhealthy": False,
                "healthy_z_range": (0.9, 2.5),
            },
        ),
        (
            "half_cheetah",
            {
                "exclude_current_positions_from_observation": False,
                "forward_reward_weight": 2.0,
                "ctrl_cost_weight": 0.5,
            },
        ),
        ("swimmer", {"exclude_current_positions_from_observation": False, "ctrl_cost_weight": 0.1, "frame_skip": 2}),
    ],
)
def test_gymnasium_kwargs(name, kwargs):
    ref, env = pair(name, num_envs=2, seed=1, **kwargs)
    assert env.observation_spec["observation"].shape == ref.observation_spec["observation"].shape
    ref.reset(), env.reset()
    copy_state(ref, env)
    assert_same_steps(ref, env, 20)


@pytest.mark.parametrize(
    "name, kwargs",
    [("half_cheetah", {"reset_noise_scale": 0.5}), ("swimmer", {"reset_noise_scale": 0.3})],
)
def test_reset_noise_matches_gymnasium_backend(name, kwargs):
    """HalfCheetah draws Gaussian qvel noise, Swimmer uniform: both backends draw the same from one seed."""
    ref, env = pair(name, num_envs=4, seed=11, **kwargs)
    for _ in range(2):  # the second reset draws on from the same generators
        a, b = ref.reset(), env.reset()
        torch.testing.assert_close(b["observation"], a["observation"], atol=0, rtol=0)
    assert_same_steps(ref, env, 10)


@pytest.mark.parametrize("name", ["half_cheetah", "swimmer"])
def test_unterminated_robots_run_to_the_time_limit(name):
    space = get_design_space(name)
    env = make_env(name, design=space.high, num_envs=2, seed=0, max_episode_steps=60, backend="batched")
    td = env.rollout(60, break_when_any_done=False)
    assert not td["next", "terminated"].any()
    assert td["next", "truncated"][:, -1].all() and not td["next", "truncated"][:, :-1].any()
    assert torch.isfinite(td["next", "observation"]).all()


def pendulum_yaml(tmp_path):
    """A user's robot YAML (copied from hopper.yaml) of an env class backend='batched' lacks."""
    spec = yaml.safe_load((ROBOTS_DIR / "hopper.yaml").read_text())
    spec.pop("height_scaled")
    spec.update(name="my_pendulum", env_id="InvertedPendulum-v5", base_xml="inverted_pendulum.xml", root_body="cart")
    spec["parameters"] = [
        {"name": "pole_length", "kind": "length_scale", "low": 0.5, "high": 2.0, "default": 1.0, "geoms": ["cpole"]}
    ]
    path = tmp_path / "my_pendulum.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_unsupported_robot_falls_back_to_the_gymnasium_backend(tmp_path):
    path = pendulum_yaml(tmp_path)
    assert supports_env_id("HalfCheetah-v5") and supports_env_id("Swimmer-v5")
    assert not supports_env_id("InvertedPendulum-v5")
    with pytest.raises(ValueError, match="is not supported by backend='batched'"):
        BatchedMujocoEnv(path)  # the class itself still refuses
    message = r"^env_id 'InvertedPendulum-v5' .* runs on backend='gymnasium' instead$"
    with pytest.warns(UserWarning, match=message):
        base = make_robot_env(path, num_envs=2, design=[1.5], seed=0)
    assert isinstance(base, MujocoDesignEnv) and base.backend == "gymnasium"
    try:  # as env=robot env.robot=<yaml> builds it: registered, then make_env with the config's nthread
        register_robot(path)
        with pytest.warns(UserWarning, match=message):
            env = make_env("my_pendulum", num_envs=2, seed=0, backend="batched", nthread=2)
        assert isinstance(env.base_env, MujocoDesignEnv)
        check_env_specs(env)
        td = env.rollout(5, break_when_any_done=False)
        assert td["next", "observation"].shape == (2, 5, 4)
    finally:
        ENVS.pop("my_pendulum", None)
        robot_module._LOADED.pop("my_pendulum", None)


def test_several_designs_per_batch_share_models():
    space = get_design_space("walker2d")
    designs = space.sample(2, generator=torch.Generator().manual_seed(0))
    theta = designs.repeat_interleave(2, dim=0)  # the trainer's layout: a group of sub-envs per design
    env = make_env("walker2d", design=theta, num_envs=4, seed=0, backend="batched")
    base = env.base_env
    torch.testing.assert_close(base.design, theta)
    assert base.mj_model(0) is base.mj_model(1) and base.mj_model(2) is base.mj_model(3)
    assert base.mj_model(1) is not base.mj_model(2)
    assert base.mj_data(0) is not base.mj_data(1)
    assert base.mj_model(0).body_mass.sum() != base.mj_model(2).body_mass.sum()
    data = env.rollout(5, break_when_any_done=False)
    assert torch.isfinite(data["next", "observation"]).all()
    torch.testing.assert_close(data["next", "design"][:, 0], space.normalize(theta).float())


def test_partial_reset_matches_gymnasium_backend():
    ref, env = pair("hopper", num_envs=3, seed=0, max_episode_steps=6)
    ref.reset(), env.reset()
    zeros = torch.zeros(3, 3)
    for _ in range(2):
        a, b = step(ref, zeros), step(env, zeros)
    mask = torch.tensor([[True], [False], [True]])
    ra = ref.reset(a.clone().set("_reset", mask))
    rb = env.reset(b.clone().set("_reset", mask))
    assert env.base_env.step_count.tolist() == [0, 2, 0]
    torch.testing.assert_close(rb["observation"][1], b["observation"][1])
    assert not torch.equal(rb["observation"][0], b["observation"][0])
    # the same per-sub-env generators: the same reset noise as the gymnasium backend
    torch.testing.assert_close(rb["observation"], ra["observation"], atol=1e-6, rtol=0)
    out = assert_same_steps(ref, env, 4)
    assert out["truncated"][:, 0].tolist() == [False, True, False]


def test_specs_and_truncation():
    # The collector with partial resets runs on both backends in test_mujoco_env.py.
    for name in ROBOTS:
        check_env_specs(make_env(name, num_envs=3, seed=0, backend="batched"))
    env = make_env("hopper", seed=0, terminate_when_unhealthy=False, backend="batched")
    assert env.base_env.max_episode_steps == 1000
    td = env.rollout(1000, break_when_any_done=False)
    truncated = td["next", "truncated"][0, :, 0]
    assert not truncated[:-1].any() and truncated[-1]


def test_set_design_matches_gymnasium_backend():
    ref, env = pair("ant", num_envs=2, seed=3)
    ref.reset(), env.reset()
    copy_state(ref, env)
    assert_same_steps(ref, env, 3)
    base = env.base_env
    version, qpos = base.design_version, base.mj_data(1).qpos.copy()
    new = get_design_space("ant").sample(1, generator=torch.Generator().manual_seed(4))[0]
    for e in (ref, env):
        e.transform.set_design(new, env_ids=[1])
    assert base.design_version == version + 1
    np.testing.assert_array_equal(base.mj_data(1).qpos, qpos)  # state carried over
    assert base.mj_model(1) is base.morphed(1).model is not base.mj_model(0)
    assert_same_steps(ref, env, 10, seed=1)
    env.transform.set_design(new, env_ids=[1])  # unchanged: nothing rebuilt
    assert base.design_version == version + 1
    # a reset spawns the new body as the gymnasium backend does
    a, b = ref.reset(), env.reset()
    torch.testing.assert_close(b["observation"], a["observation"], atol=1e-6, rtol=0)


def test_explosion_hook_and_nan_raise_design_failure():
    env = make_env("hopper", num_envs=2, seed=0, explode_at_step=3, backend="batched")
    with pytest.warns(RuntimeWarning, match="MuJoCo: Nan, Inf or huge value in QVEL"):
        with pytest.raises(DesignFailure) as info:
            env.rollout(5, break_when_any_done=False)
    err = info.value
    assert err.env_name == "hopper" and err.sub_env == 0
    assert str(err) == (
        "hopper: design {leg_length=1, foot_length=1} failed: sub-env 0 at step 3: MuJoCo warning "
        "mjWARN_BADQVEL (non-finite or huge state: the simulation is unstable)"
    )
    env = BatchedMujocoEnv("walker2d", num_envs=3, design=[[1.0] * 7, [1.0] * 7, [0.8] * 7], seed=0)
    env.reset()
    env.mj_data(2).qvel[:] = np.nan
    with pytest.warns(RuntimeWarning, match="MuJoCo"):
        with pytest.raises(
            DesignFailure, match=r"walker2d: design \{torso_length=0.8, .*\} failed: sub-env 2 at step 1"
        ) as info:
            step(env, torch.zeros(3, 6))
    assert info.value.sub_env == 2
    env = BatchedMujocoEnv("hopper", seed=0)
    env.init_qpos[0, 2] = np.nan
    with pytest.raises(DesignFailure, match="sub-env 0 at step 0: non-finite observation, qpos or qvel"):
        env.reset()


def test_bad_backend_and_kwargs():
    with pytest.raises(ValueError, match="backend='jax' is invalid: choose from gymnasium, batched"):
        make_env("hopper", backend="jax")
    with pytest.raises(ValueError, match="does not render"):
        make_env("hopper", backend="batched", render_mode="rgb_array")
    with pytest.raises(TypeError, match="no_such_kwarg"):
        make_env("hopper", backend="batched", no_such_kwarg=1)
    with pytest.raises(ValueError, match="xml_file is set by the design"):
        make_env("hopper", backend="batched", xml_file="hopper.xml")
    with pytest.raises(ValueError, match="explode_at_step=0 is invalid"):
        make_env("hopper", backend="batched", explode_at_step=0)
    with pytest.raises(ValueError, match="nthread=0 is invalid"):
        make_env("hopper", backend="batched", nthread=0)
    assert make_env("hopper", num_envs=2, backend="batched", nthread=8).base_env.nthread == 2
    with pytest.raises(TypeError):
        make_env("cartpole", backend="batched")

"""MuJoCo design envs through make_env: gymnasium equivalence, TorchRL contract, failures."""

import pickle
import xml.etree.ElementTree as ET

import gymnasium
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import RandomPolicy, check_env_specs

from ecode.envs import (
    DesignConditioning,
    DesignFailure,
    MujocoDesignEnv,
    get_design_space,
    make_env,
    register_robot,
)
from ecode.envs.mujoco import BUNDLED_ROBOTS, RobotSpec, load_robot
from ecode.envs.mujoco import robot as robot_module
from ecode.envs.registry import ENVS

ROBOTS = sorted(BUNDLED_ROBOTS)


def broken_ant_xml(path):
    """ant.xml without leg 1's lower link, edited as text (independently of MjSpec)."""
    tree = ET.parse(load_robot("ant").base_xml)
    parents = {child: parent for parent in tree.iter() for child in parent}
    body = parents[tree.find(".//geom[@name='left_ankle_geom']")]
    parents[body].remove(body)
    actuator = tree.find("actuator")
    actuator.remove(actuator.find("motor[@joint='ankle_1']"))
    tree.write(path)
    return str(path)


def reference_env(name, tmp_path):
    robot = load_robot(name)
    if robot.remove:
        return gymnasium.make(robot.env_id, xml_file=broken_ant_xml(tmp_path / "ant_broken.xml"))
    return gymnasium.make(robot.env_id)


def step(env, action):
    action = torch.as_tensor(action, dtype=torch.float32).reshape(*env.batch_size, -1)
    return env.step(TensorDict({"action": action}, batch_size=env.batch_size))["next"]


@pytest.mark.parametrize("name", ROBOTS)
def test_default_design_matches_gymnasium(name, tmp_path):
    ref = reference_env(name, tmp_path)
    env = make_env(name, backend="gymnasium", seed=3)
    ref.reset(seed=3)
    env.reset()
    ours, theirs = env.base_env.gym_env(0), ref.unwrapped
    # the same reset noise, each around its own spawn pose
    np.testing.assert_allclose(ours.data.qpos - ours.init_qpos, theirs.data.qpos - theirs.init_qpos, atol=1e-12)
    np.testing.assert_array_equal(ours.data.qvel, theirs.data.qvel)
    # from the same state, the same observations, rewards and terminations
    ours.set_state(theirs.data.qpos.copy(), theirs.data.qvel.copy())
    rng = np.random.default_rng(0)
    space = ref.action_space
    for t in range(50):
        action = rng.uniform(space.low, space.high).astype(np.float32)
        obs, reward, terminated, _, _ = ref.step(action)
        out = step(env, action)
        np.testing.assert_array_equal(out["observation"][0].numpy(), obs.astype(np.float32), err_msg=f"step {t}")
        assert out["reward"].item() == np.float32(reward)
        assert out["terminated"].item() == terminated
        if terminated:
            break
    assert t >= 10


@pytest.mark.parametrize("name", ROBOTS)
def test_make_env_specs(name):
    env = make_env(name, backend="gymnasium", num_envs=2, seed=0)
    assert isinstance(env, TransformedEnv) and isinstance(env.base_env, MujocoDesignEnv)
    assert isinstance(env.transform, DesignConditioning)
    assert env.batch_size == (2,)
    assert env.base_env.max_episode_steps == 1000 and isinstance(env.base_env.max_episode_steps, int)
    check_env_specs(env)
    td = env.rollout(3)
    space = get_design_space(name)
    assert td["next", "observation"].dtype == torch.float32
    assert td["next", "design"].shape == (2, 3, space.dim)
    assert td["next", "reward"].shape == (2, 3, 1) and td["next", "reward"].dtype == torch.float32
    for key in ("done", "terminated", "truncated"):
        assert td["next", key].shape == (2, 3, 1) and td["next", key].dtype == torch.bool
    ctrlrange = torch.as_tensor(env.base_env.gym_env(0).model.actuator_ctrlrange, dtype=torch.float32)
    torch.testing.assert_close(env.action_spec.space.low, ctrlrange[:, 0].expand(2, -1))
    torch.testing.assert_close(env.action_spec.space.high, ctrlrange[:, 1].expand(2, -1))


def test_one_design_per_sub_env():
    space = get_design_space("walker2d")
    designs = space.sample(2, generator=torch.Generator().manual_seed(0))
    theta = designs.repeat_interleave(2, dim=0)  # the trainer's layout: a group of sub-envs per design
    env = make_env("walker2d", backend="gymnasium", design=theta, num_envs=4, seed=0)
    base = env.base_env
    torch.testing.assert_close(base.design, theta)
    assert base.morphed(0) is base.morphed(1) and base.morphed(2) is base.morphed(3)
    assert base.morphed(1) is not base.morphed(2)
    masses = [base.gym_env(i).model.body_mass.sum() for i in range(4)]
    assert masses[0] == masses[1] != masses[2] == masses[3]
    td = env.reset()
    torch.testing.assert_close(td["design"], space.normalize(theta))
    data = env.rollout(5, break_when_any_done=False)
    assert torch.isfinite(data["next", "observation"]).all()


def test_partial_reset_and_truncation():
    env = make_env("hopper", backend="gymnasium", num_envs=3, seed=0, max_episode_steps=4)
    env.reset()
    zeros = torch.zeros(3, 3)
    for _ in range(2):
        out = step(env, zeros)
    before = out["observation"].clone()
    # as the collector does: the data of the sub-envs not reset come with the "_reset" mask
    reset = env.reset(out.clone().set("_reset", torch.tensor([[True], [False], [False]])))
    assert env.base_env.step_count.tolist() == [0, 2, 2]
    assert not torch.equal(reset["observation"][0], before[0])
    torch.testing.assert_close(reset["observation"][1:], before[1:])
    for _ in range(2):
        out = step(env, zeros)
    assert out["truncated"][:, 0].tolist() == [False, True, True]
    assert out["done"][:, 0].tolist() == (out["truncated"] | out["terminated"])[:, 0].tolist()


def test_truncation_at_1000_steps():
    # gymnasium kwargs pass through: never terminate, so the time limit ends the episode
    env = make_env("hopper", backend="gymnasium", seed=0, terminate_when_unhealthy=False)
    td = env.rollout(1000, break_when_any_done=False)
    truncated = td["next", "truncated"][0, :, 0]
    assert not truncated[:-1].any() and truncated[-1]
    assert not td["next", "terminated"].any()


@pytest.mark.parametrize("backend", ["gymnasium", "batched"])
def test_collector_resets_done_sub_envs(backend):
    env = make_env(
        "hopper", design=[[1.0, 1.0], [0.25, 4.0]], num_envs=2, seed=0, max_episode_steps=30, backend=backend
    )
    assert env.base_env.max_episode_steps == 30
    collector = Collector(
        env,
        RandomPolicy(env.full_action_spec),
        frames_per_batch=100,
        total_frames=200,
        auto_register_policy_transforms=False,
    )
    for data in collector:
        assert data["next", "observation"].dtype == torch.float32
        assert data["next", "done"].any()
        assert (env.base_env.step_count <= 30).all()
    collector.shutdown()


def test_seeding():
    a = make_env("ant", backend="gymnasium", num_envs=2, seed=5).reset()["observation"]
    b = make_env("ant", backend="gymnasium", num_envs=2, seed=5).reset()["observation"]
    c = make_env("ant", backend="gymnasium", num_envs=2, seed=6).reset()["observation"]
    torch.testing.assert_close(a, b)
    assert not torch.equal(a[0], a[1]) and not torch.equal(a, c)
    # sub-env 1 of seed 5 is seeded like sub-env 0 of seed 6
    torch.testing.assert_close(a[1], c[0])


def test_short_legs_are_healthy_at_step_zero():
    design = [0.5] * 6  # thighs, shins and feet at half length: stands below gymnasium's 1.0 limit
    env = make_env("humanoid", backend="gymnasium", design=design, seed=0)
    assert env.base_env.morphed(0).standing_height < 1.0
    env.reset()
    assert not step(env, torch.zeros(1, 17))["terminated"].any()


def test_set_design_rebuilds_changed_sub_envs():
    env = make_env("hopper", backend="gymnasium", num_envs=2, seed=0)
    env.reset()
    step(env, torch.zeros(2, 3))
    base = env.base_env
    version, qpos = base.design_version, base.gym_env(1).data.qpos.copy()
    old = base.gym_env(0)
    env.transform.set_design([2.0, 1.0], env_ids=[1])
    assert base.design[:, 0].tolist() == [1.0, 2.0] and base.design_version == version + 1
    assert base.gym_env(0) is old and base.morphed(1).design == (2.0, 1.0)
    np.testing.assert_array_equal(base.gym_env(1).data.qpos, qpos)  # state carried over
    out = step(env, torch.zeros(2, 3))
    torch.testing.assert_close(out["design"][1], get_design_space("hopper").normalize([2.0, 1.0]))
    env.transform.set_design([2.0, 1.0], env_ids=[1])  # unchanged: nothing rebuilt
    assert base.design_version == version + 1


def test_explosion_hook_raises_design_failure():
    env = make_env("hopper", backend="gymnasium", num_envs=2, seed=0, explode_at_step=3)
    with pytest.warns(RuntimeWarning, match="MuJoCo: Nan, Inf or huge value in QVEL"):
        with pytest.raises(DesignFailure) as info:
            env.rollout(5, break_when_any_done=False)
    err = info.value
    assert isinstance(err, RuntimeError) and err.env_name == "hopper" and err.sub_env == 0
    assert err.design == {"leg_length": 1.0, "foot_length": 1.0}
    assert str(err) == (
        "hopper: design {leg_length=1, foot_length=1} failed: sub-env 0 at step 3: MuJoCo warning "
        "mjWARN_BADQVEL (non-finite or huge state: the simulation is unstable)"
    )
    again = pickle.loads(pickle.dumps(err))
    assert (again.env_name, again.design, again.reason, again.sub_env) == ("hopper", err.design, err.reason, 0)


def test_nan_state_raises_design_failure_naming_the_sub_env():
    env = MujocoDesignEnv("walker2d", num_envs=3, design=[[1.0] * 7, [1.0] * 7, [0.8] * 7], seed=0)
    env.reset()
    env.gym_env(2).data.qvel[:] = np.nan
    with pytest.warns(RuntimeWarning, match="MuJoCo"):
        with pytest.raises(
            DesignFailure, match=r"walker2d: design \{torso_length=0.8, .*\} failed: sub-env 2 at step 1"
        ) as info:
            step(env, torch.zeros(3, 6))
    assert info.value.sub_env == 2 and info.value.design["foot_left_length"] == pytest.approx(0.8)
    # a non-finite observation at reset (no MuJoCo warning) is caught too
    env = MujocoDesignEnv("hopper", seed=0)
    env.gym_env(0).init_qpos[2] = np.nan
    with pytest.raises(DesignFailure, match="sub-env 0 at step 0: non-finite observation, qpos or qvel"):
        env.reset()
    # and not checked when asked so
    env = MujocoDesignEnv("hopper", seed=0, check_physics=False)
    env.reset()
    env.gym_env(0).data.qvel[:] = np.nan
    with pytest.warns(RuntimeWarning, match="MuJoCo"):
        step(env, torch.zeros(1, 3))


def test_compile_failure_from_make_env_and_custom_robot():
    spec = {
        "name": "thin_hopper",
        "env_id": "Hopper-v5",
        "base_xml": "hopper.xml",
        "root_body": "torso",
        "height_scaled": {"healthy_z_range": [0.7, float("inf")]},
        "parameters": [
            {
                "name": "foot_radius",
                "kind": "radius_scale",
                "low": 1e-9,
                "high": 2.0,
                "default": 1.0,
                "geoms": ["foot_geom"],
            },
        ],
    }
    try:
        register_robot(RobotSpec.from_dict(spec))
        assert make_env("thin_hopper", backend="gymnasium", design=[2.0], num_envs=2, seed=0).rollout(2).shape == (2, 2)
        with pytest.raises(
            DesignFailure, match=r"thin_hopper: design \{foot_radius=1e-09\} failed: the model does not compile"
        ):
            make_env("thin_hopper", backend="gymnasium", design=[1e-9])
        with pytest.raises(ValueError, match="already registered"):
            register_robot(RobotSpec.from_dict(spec))
    finally:
        ENVS.pop("thin_hopper", None)
        robot_module._LOADED.pop("thin_hopper", None)


def test_bad_designs_and_kwargs():
    with pytest.raises(ValueError, match="expects 2"):
        make_env("hopper", backend="gymnasium", design=[1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"'leg_length' = 0.1 is outside \[0.25, 4.0\]"):
        make_env("hopper", backend="gymnasium", design=[[1.0, 1.0], [0.1, 1.0]], num_envs=2)
    with pytest.raises(ValueError, match="design shape"):
        make_env("hopper", backend="gymnasium", design=[[1.0, 1.0]] * 3, num_envs=2)
    with pytest.raises(ValueError, match="xml_file is set by the design"):
        make_env("hopper", backend="gymnasium", xml_file="hopper.xml")
    with pytest.raises(ValueError, match="explode_at_step=0 is invalid"):
        make_env("hopper", backend="gymnasium", explode_at_step=0)
    with pytest.raises(TypeError):
        make_env("hopper", backend="gymnasium", no_such_kwarg=1)

"""Morphing MuJoCo robots: compiled models of random and corner designs (no gymnasium)."""

import itertools

import mujoco
import numpy as np
import pytest
import torch

from ecode.envs import DesignFailure, export_design_xml, get_design_space
from ecode.envs.mujoco import BUNDLED_ROBOTS, RobotSpec, load_robot, morph_design
from ecode.envs.mujoco.morph import robot_geom_ids

ROBOTS = sorted(BUNDLED_ROBOTS)
#: random designs per robot (plus its corners below): 6 x 40 + corners ~ 300 designs
RANDOM_PER_ROBOT = 40
CORNERS_PER_ROBOT = 8


def corner_designs(robot, n, rng):
    """All-low, all-high and ``n - 2`` random corners of the robot's box."""
    space = robot.design_space
    low, high = np.array(space.low), np.array(space.high)
    corners = [low, high]
    if space.dim <= 3:
        corners = [np.where(bits, high, low) for bits in itertools.product([0, 1], repeat=space.dim)]
    else:
        corners += [np.where(rng.random(space.dim) < 0.5, high, low) for _ in range(n - 2)]
    return corners


def designs_for(name):
    robot = load_robot(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    sampled = robot.design_space.sample(RANDOM_PER_ROBOT, generator=torch.Generator().manual_seed(len(name)))
    return robot, [*corner_designs(robot, CORNERS_PER_ROBOT, rng), *sampled.double().numpy()]


def capsule_ends(model, g):
    """Ends of a compiled capsule/cylinder's axis in its body frame."""
    axis = np.zeros(3)
    mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, 1.0]), model.geom_quat[g])
    half = model.geom_size[g, 1]
    return model.geom_pos[g] - half * axis, model.geom_pos[g] + half * axis


def attachment(model, child):
    """Where a compiled child body hangs from its parent (parent frame): its pivot, else its origin."""
    pivots = [
        j
        for j in range(model.body_jntadr[child], model.body_jntadr[child] + model.body_jntnum[child])
        if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_BALL)
    ]
    if not pivots:
        return model.body_pos[child].copy()
    offset = np.zeros(3)
    mujoco.mju_rotVecQuat(offset, model.jnt_pos[pivots[0]], model.body_quat[child])
    return model.body_pos[child] + offset


def segment_offsets(model, geom_name):
    """(length, {child body: offset of its attachment from the nearest segment end})."""
    g = model.geom(geom_name).id
    body = model.geom_bodyid[g]
    a, b = capsule_ends(model, g)
    offsets = {}
    for child in np.flatnonzero(model.body_parentid == body):
        if child == body:
            continue
        p = attachment(model, child)
        end = a if np.linalg.norm(p - a) < np.linalg.norm(p - b) else b
        offsets[int(child)] = p - end
    return np.linalg.norm(b - a), offsets


def floor_distances(model, init_qpos, root):
    data = mujoco.MjData(model)
    data.qpos[:] = init_qpos
    mujoco.mj_kinematics(model, data)
    floor = model.geom("floor").id
    fromto = np.zeros(6)
    return np.array(
        [mujoco.mj_geomDistance(model, data, floor, int(g), 10.0, fromto) for g in robot_geom_ids(model, root)]
    )


@pytest.mark.parametrize("name", ROBOTS)
def test_random_and_corner_designs(name):
    robot, designs = designs_for(name)
    default = morph_design(robot)
    default_model = default.model
    segments = [(p, g) for p in robot.parameters if p.kind != "radius_scale" for g in p.geoms]
    root = default_model.body(robot.root_body).id
    rng = np.random.default_rng(0)
    for design in designs:
        morphed = morph_design(robot, design)
        model = morphed.model
        values = dict(zip(robot.design_space.names, design))
        # every child body sits at its parent segment's (new) end, at the same offset
        for p, geom in segments:
            factor = p.factor(values[p.name])
            gid = model.geom(geom).id
            if model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE:
                assert model.geom_size[gid, 0] == pytest.approx(default_model.geom_size[gid, 0] * factor)
                continue
            length0, offsets0 = segment_offsets(default_model, geom)
            length, offsets = segment_offsets(model, geom)
            assert length == pytest.approx(length0 * factor, rel=1e-9), (geom, design)
            assert offsets.keys() == offsets0.keys()
            for child, offset in offsets.items():
                np.testing.assert_allclose(offset, offsets0[child], atol=1e-9, err_msg=f"{geom} {design}")
        # radii follow radius parameters only
        for p in robot.parameters:
            if p.kind == "radius_scale":
                for geom in p.geoms:
                    gid = model.geom(geom).id
                    assert model.geom_size[gid, 0] == pytest.approx(default_model.geom_size[gid, 0] * values[p.name])
        # masses follow the geometry
        assert model.body_mass.sum() > 0 and np.all(np.isfinite(model.body_inertia))
        # spawns standing on the floor: lowest point at z=0, no penetration
        dist = floor_distances(model, morphed.init_qpos, root)
        assert dist.min() == pytest.approx(robot.spawn_clearance, abs=1e-6), design
        assert morphed.standing_height == pytest.approx(morphed.height_ratio * morph_design(robot).standing_height)
        # a short random rollout stays finite and stable
        data = mujoco.MjData(model)
        data.qpos[:] = morphed.init_qpos
        low, high = model.actuator_ctrlrange.T
        for _ in range(10):
            data.ctrl[:] = rng.uniform(low, high)
            mujoco.mj_step(model, data, nstep=5)
        assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
        assert not data.warning.number[3:6].any(), design


@pytest.mark.parametrize("name", [n for n in ROBOTS if not load_robot(n).remove])
def test_default_design_is_the_base_model(name):
    """Up to the root's height (and the root's slide refs), the default model is the XML's.

    (ant_broken is compared with an edited ant.xml in test_mujoco_env.)
    """
    robot = load_robot(name)
    morphed = morph_design(robot)
    base = mujoco.MjModel.from_xml_path(robot.base_xml)
    model = morphed.model
    root = model.body(robot.root_body).id
    for field in ("body_mass", "body_inertia", "body_ipos", "geom_size", "geom_pos", "geom_quat", "jnt_range"):
        np.testing.assert_array_equal(getattr(model, field), getattr(base, field), err_msg=field)
    pos, base_pos = model.body_pos.copy(), base.body_pos.copy()
    pos[root, 2] = base_pos[root, 2] = 0.0
    np.testing.assert_array_equal(pos, base_pos)


def test_hopper_segments_and_health():
    robot = load_robot("hopper")
    short, long = morph_design(robot, [0.25, 1.0]), morph_design(robot, [4.0, 1.0])
    default = morph_design(robot)
    # the leg (0.5 m) is the only change: the standing height moves by 0.75 * 0.5 / +3 * 0.5
    assert default.standing_height - short.standing_height == pytest.approx(0.375)
    assert long.standing_height - default.standing_height == pytest.approx(1.5)
    assert default.gym_kwargs() == {"healthy_z_range": (0.7, float("inf"))}
    low, high = short.gym_kwargs()["healthy_z_range"]
    assert low == pytest.approx(0.7 * short.standing_height / default.standing_height) and high == float("inf")
    # a 4x longer foot capsule (its end caps unchanged) weighs about 3.5x more
    assert morph_design(robot, [1.0, 4.0]).model.body("foot").mass[0] > default.model.body("foot").mass[0] * 3.4
    # the slide joint keeps reading the world height of the torso
    qz = short.model.jnt_qposadr[short.model.joint("rootz").id]
    assert short.init_qpos[qz] == pytest.approx(short.standing_height)


def test_ant_default_extents_and_stand_pose():
    robot = load_robot("ant")
    assert robot.design_space.default == (0.2, 0.2, 0.4) * 4
    morphed = morph_design(robot)
    model = morphed.model
    # extent 0.4 <-> ant.xml's fromto (0,0,0)->(0.4,0.4,0): length 0.4 * sqrt(2)
    assert 2 * model.geom("left_ankle_geom").size[1] == pytest.approx(0.4 * np.sqrt(2))
    # spawns standing on its feet with the ankles of ant.xml's custom init_qpos
    assert morphed.init_qpos[model.jnt_qposadr[model.joint("ankle_1").id]] == 1.0
    assert 0.5 < morphed.standing_height < 0.6
    longer = morph_design(robot, [0.2, 0.2, 0.5] * 4)
    assert longer.height_ratio > 1.1
    assert longer.gym_kwargs()["healthy_z_range"][1] == pytest.approx(longer.height_ratio)


def test_ant_broken_lacks_the_front_left_lower_link():
    broken, ant = morph_design("ant_broken").model, morph_design("ant").model
    assert get_design_space("ant_broken").dim == 11
    assert "leg_1_lower" not in get_design_space("ant_broken").names
    names = {broken.geom(i).name for i in range(broken.ngeom)}
    assert "left_ankle_geom" not in names and "right_ankle_geom" in names
    assert broken.nbody == ant.nbody - 1 and broken.nu == ant.nu - 1 == 7
    assert broken.njnt == ant.njnt - 1
    with pytest.raises(KeyError):
        broken.joint("ankle_1")
    assert broken.body_mass.sum() < ant.body_mass.sum()


def test_max_humanoid_lower_arm_moves_the_hand():
    robot = load_robot("max_humanoid")
    design = list(robot.design_space.default)
    design[robot.design_space.names.index("right_lower_arm_length")] = 1.5
    design[robot.design_space.names.index("right_lower_arm_radius")] = 0.5
    model, base = morph_design(robot, design).model, morph_design(robot).model
    hand, larm = model.geom("right_hand").id, model.geom("right_larm").id

    def distal(m):
        ends = capsule_ends(m, larm)
        return min(ends, key=lambda e: np.linalg.norm(m.geom_pos[hand] - e))

    end0, end = distal(base), distal(model)
    assert np.linalg.norm(end - end0) == pytest.approx(0.5 * 2 * base.geom_size[larm, 1])
    np.testing.assert_allclose(model.geom_pos[hand] - end, base.geom_pos[hand] - end0, atol=1e-12)
    assert model.geom_size[larm, 0] == pytest.approx(0.5 * base.geom_size[larm, 0])
    assert model.geom_size[hand, 0] == base.geom_size[hand, 0]


def test_bad_designs_give_the_design_space_error():
    with pytest.raises(ValueError, match="expects 2"):
        morph_design("hopper", [1.0])
    with pytest.raises(ValueError, match=r"'foot_length' = 5.0 is outside \[0.25, 4.0\]"):
        morph_design("hopper", [1.0, 5.0])
    with pytest.raises(ValueError, match=r"'leg_3_lower' = 0.6 is outside \[0.1, 0.5\]"):
        morph_design("ant", [0.2, 0.2, 0.4] * 2 + [0.2, 0.2, 0.6] + [0.2, 0.2, 0.4])
    with pytest.raises(ValueError, match="expects 11"):
        export_design_xml("ant_broken", [0.2] * 12, "unused.xml")
    with pytest.raises(ValueError, match="unknown robot 'snake'"):
        morph_design("snake")


def test_compile_failure_raises_design_failure():
    spec = {
        "name": "thin_hopper",
        "env_id": "Hopper-v5",
        "base_xml": "hopper.xml",
        "root_body": "torso",
        "parameters": [
            # a foot this thin has no inertia: MuJoCo refuses to compile it
            {
                "name": "foot_radius",
                "kind": "radius_scale",
                "low": 1e-9,
                "high": 1.0,
                "default": 1.0,
                "geoms": ["foot_geom"],
            },
        ],
    }
    robot = RobotSpec.from_dict(spec)
    assert morph_design(robot).model.nu == 3
    with pytest.raises(
        DesignFailure, match=r"thin_hopper: design \{foot_radius=1e-09\} failed: the model does not compile"
    ):
        morph_design(robot, [1e-9])


@pytest.mark.parametrize("name", ROBOTS)
def test_exported_xml_loads(name, tmp_path):
    robot = load_robot(name)
    design = robot.design_space.sample(1, generator=torch.Generator().manual_seed(1))[0]
    path = export_design_xml(name, design, tmp_path / "designs" / f"{name}.xml")
    loaded = mujoco.MjModel.from_xml_path(str(path))
    model = morph_design(robot, design).model
    assert (loaded.nbody, loaded.nq, loaded.nu) == (model.nbody, model.nq, model.nu)
    np.testing.assert_allclose(loaded.body_mass, model.body_mass, rtol=1e-4)
    np.testing.assert_allclose(loaded.qpos0, model.qpos0, atol=1e-5)

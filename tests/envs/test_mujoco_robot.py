"""Robot YAML files: the bundled design spaces, and defining a new robot without Python."""

import shutil
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
import yaml

from ecode.envs import get_design_space, make_env, register_robot
from ecode.envs.mujoco import BUNDLED_ROBOTS, MorphParameter, RobotSpec, load_robot, morph_design
from ecode.envs.mujoco import robot as robot_module
from ecode.envs.mujoco.robot import ROBOTS_DIR, resolve_xml
from ecode.envs.registry import ENVS

SPACES = {  # name: (dim, low, high, default)
    "hopper": (2, 0.25, 4.0, (1.0,) * 2),
    "walker2d": (7, 0.8, 1.2, (1.0,) * 7),
    "ant": (12, 0.1, 0.5, (0.2, 0.2, 0.4) * 4),
    "ant_broken": (11, 0.1, 0.5, (0.2, 0.2) + (0.2, 0.2, 0.4) * 3),
    "humanoid": (6, 0.5, 1.5, (1.0,) * 6),
    "max_humanoid": (16, 0.5, 1.5, (1.0,) * 16),
    "half_cheetah": (6, 0.25, 4.0, (1.0,) * 6),
    "swimmer": (3, 0.25, 4.0, (1.0,) * 3),
}


@pytest.mark.parametrize("name", sorted(BUNDLED_ROBOTS))
def test_bundled_design_spaces(name):
    dim, low, high, default = SPACES[name]
    space = get_design_space(name)
    assert space is load_robot(name).design_space and space.name == name
    assert space.dim == dim and space.default == default
    assert set(space.low) == {low} and set(space.high) == {high}
    assert (ROBOTS_DIR / f"{name}.yaml").is_file()


def test_parameter_names():
    assert get_design_space("hopper").names == ("leg_length", "foot_length")
    assert get_design_space("walker2d").names[:4] == ("torso_length", "thigh_length", "leg_length", "foot_length")
    assert get_design_space("ant").names[:3] == ("leg_1_hip", "leg_1_upper", "leg_1_lower")
    assert get_design_space("max_humanoid").names[:2] == ("right_thigh_length", "right_thigh_radius")
    assert get_design_space("half_cheetah").names == (
        "bthigh_length",
        "bshin_length",
        "bfoot_length",
        "fthigh_length",
        "fshin_length",
        "ffoot_length",
    )
    assert get_design_space("swimmer").names == ("torso_length", "mid_length", "back_length")


def test_new_robot_from_a_copied_yaml(tmp_path):
    spec = yaml.safe_load((ROBOTS_DIR / "hopper.yaml").read_text())
    shutil.copy(load_robot("hopper").base_xml, tmp_path / "my_hopper.xml")
    spec.update(name="my_hopper", base_xml="./my_hopper.xml")
    spec["parameters"] = [
        {
            "name": "thigh_length",
            "kind": "length_scale",
            "low": 0.5,
            "high": 2.0,
            "default": 1.0,
            "geoms": ["thigh_geom"],
        },
        {
            "name": "limb_radius",
            "kind": "radius_scale",
            "low": 0.5,
            "high": 2.0,
            "default": 1.0,
            "geoms": ["thigh_geom", "leg_geom"],
        },
    ]
    path = tmp_path / "my_hopper.yaml"
    path.write_text(yaml.safe_dump(spec))
    try:
        robot = register_robot(path)
        assert robot.base_xml == str(tmp_path / "my_hopper.xml")
        env = make_env("my_hopper", design=[2.0, 0.5], num_envs=2, seed=0)
        assert env.base_env.morphed(0).standing_height == pytest.approx(1.21 + 0.45)
        assert env.rollout(3)["next", "design"].shape == (2, 3, 2)
    finally:
        ENVS.pop("my_hopper", None)
        robot_module._LOADED.pop("my_hopper", None)


def test_half_cheetah_spawns_where_gymnasium_does():
    """The default design spawns half_cheetah.xml's pose (the torso at z=0.7, every qpos 0);
    a design spawns its lowest point as high above the floor."""
    morphed = morph_design("half_cheetah")
    base = mujoco.MjModel.from_xml_path(load_robot("half_cheetah").base_xml)
    np.testing.assert_array_equal(morphed.model.body_pos, base.body_pos)
    np.testing.assert_array_equal(morphed.init_qpos, np.zeros(9))
    long_legs = morph_design("half_cheetah", [2.0] * 6)
    assert long_legs.standing_height > morphed.standing_height
    assert long_legs.model.body_mass.sum() == pytest.approx(14.0)  # half_cheetah.xml's settotalmass


def test_swimmer_xml_is_gymnasiums_model_with_named_links():
    """robots/swimmer.xml: gymnasium's swimmer.xml with named, non-colliding link geoms, raised onto the floor."""
    ours = mujoco.MjModel.from_xml_path(str(ROBOTS_DIR / "swimmer.xml"))
    theirs = mujoco.MjModel.from_xml_path(resolve_xml("swimmer.xml"))
    for field in ("body_mass", "body_inertia", "body_quat", "geom_size", "jnt_range", "dof_armature"):
        np.testing.assert_array_equal(getattr(ours, field), getattr(theirs, field), err_msg=field)
    np.testing.assert_array_equal(ours.actuator_gear, theirs.actuator_gear)
    for field in ("timestep", "density", "viscosity", "integrator"):
        assert getattr(ours.opt, field) == getattr(theirs.opt, field), field
    np.testing.assert_array_equal(ours.body_pos[2:], theirs.body_pos[2:])
    assert ours.body_pos[1, 2] - theirs.body_pos[1, 2] == pytest.approx(0.1)  # the links' radius
    links = [ours.geom(f"{name}_geom").id for name in ("torso", "mid", "back")]
    assert (ours.geom_contype[links] == 1).all() and (ours.geom_conaffinity == 0).all()  # nothing can collide
    np.testing.assert_array_equal(ours.geom_contype[[0]], [0])
    assert load_robot("swimmer").base_xml == str(ROBOTS_DIR / "swimmer.xml")


def test_length_kind_uses_its_reference():
    p = MorphParameter("reach", "length", 0.1, 1.0, 0.5, ["left_ankle_geom"], reference=0.25)
    assert p.factor(0.5) == 2.0
    assert MorphParameter("reach", "length", 0.1, 1.0, 0.5, "left_ankle_geom").reference == 0.5


def base_spec(**changes):
    spec = {
        "name": "bot",
        "env_id": "Hopper-v5",
        "base_xml": "hopper.xml",
        "root_body": "torso",
        "parameters": [
            {"name": "leg", "kind": "length_scale", "low": 0.5, "high": 2.0, "default": 1.0, "geoms": ["leg_geom"]}
        ],
    }
    spec.update(changes)
    return spec


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"colour": "red"}, r"robot 'bot': unknown keys \['colour'\]"),
        (
            {"parameters": [{"name": "leg", "kind": "length_scale", "low": 0.5, "high": 2.0, "default": 1.0}]},
            r"parameter 'leg' is missing keys \['geoms'\]",
        ),
        (
            {
                "parameters": [
                    {"name": "leg", "kind": "width", "low": 0.5, "high": 2.0, "default": 1.0, "geoms": ["leg_geom"]}
                ]
            },
            "kind 'width' is invalid: choose from length_scale, length, radius_scale",
        ),
        (
            {
                "parameters": [
                    {
                        "name": "leg",
                        "kind": "radius_scale",
                        "low": 0.5,
                        "high": 2.0,
                        "default": 1.0,
                        "geoms": ["leg_geom"],
                        "reference": 1.0,
                    }
                ]
            },
            "reference is only allowed for kind 'length'",
        ),
        (
            {
                "parameters": [
                    {
                        "name": "leg",
                        "kind": "length_scale",
                        "low": 0.0,
                        "high": 2.0,
                        "default": 1.0,
                        "geoms": ["leg_geom"],
                    }
                ]
            },
            "scale factors must be > 0",
        ),
        (
            {
                "parameters": [
                    {
                        "name": "leg",
                        "kind": "length_scale",
                        "low": 2.0,
                        "high": 0.5,
                        "default": 1.0,
                        "geoms": ["leg_geom"],
                    }
                ]
            },
            "low 2.0 must be smaller than high 0.5",
        ),
        ({"base_xml": "no_such_robot.xml"}, "base_xml .* is not a file"),
        ({"max_episode_steps": 0}, "max_episode_steps=0 is invalid"),
        (
            {"env_kwargs": {"healthy_z_range": [0.1, 1.0]}, "height_scaled": {"healthy_z_range": [0.7, 2.0]}},
            "env_kwargs may not set 'healthy_z_range'",
        ),
    ],
)
def test_bad_robot_definitions(changes, message):
    with pytest.raises(ValueError, match=message):
        RobotSpec.from_dict(base_spec(**changes))


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"root_body": "head"}, "root_body 'head' is not a body"),
        (
            {
                "parameters": [
                    {
                        "name": "leg",
                        "kind": "length_scale",
                        "low": 0.5,
                        "high": 2.0,
                        "default": 1.0,
                        "geoms": ["tail_geom"],
                    }
                ]
            },
            "geom 'tail_geom' of parameter 'leg' is not a geom",
        ),
        ({"init_qpos": {"tail_joint": 1.0}}, "init_qpos joint 'tail_joint' is not a hinge or slide joint"),
        ({"remove": ["tail_geom"]}, "remove geom 'tail_geom' is not a geom"),
    ],
)
def test_robot_names_are_checked_against_the_xml(changes, message):
    robot = RobotSpec.from_dict(base_spec(**changes))
    with pytest.raises(ValueError, match=message):
        morph_design(robot)


def test_unknown_robot_and_file():
    with pytest.raises(ValueError, match="unknown robot 'snake': choose from ant, ant_broken"):
        load_robot("snake")
    with pytest.raises(ValueError, match="robot file 'missing.yaml' does not exist"):
        load_robot("missing.yaml")


def test_segments_given_by_other_orientations(tmp_path):
    """A capsule oriented by axisangle (not quat) morphs like the same capsule given by quat."""
    tree = ET.parse(load_robot("hopper").base_xml)
    foot = tree.find(".//geom[@name='foot_geom']")
    del foot.attrib["quat"]
    foot.set("axisangle", "0 1 0 -90")  # compiler angle="degree"
    tree.write(tmp_path / "hopper_axisangle.xml")
    spec = yaml.safe_load((ROBOTS_DIR / "hopper.yaml").read_text())
    spec.update(name="hopper_axisangle", base_xml="hopper_axisangle.xml")
    robot = RobotSpec.from_dict(spec, base_dir=tmp_path)
    for design in ([1.0, 1.0], [0.5, 3.0]):
        ours, ref = morph_design(robot, design).model, morph_design("hopper", design).model
        np.testing.assert_allclose(ours.geom_pos, ref.geom_pos, atol=1e-12)
        np.testing.assert_allclose(ours.geom_size, ref.geom_size, atol=1e-12)
        np.testing.assert_allclose(ours.body_pos, ref.body_pos, atol=1e-12)

"""Builds the MuJoCo model of one design: edit the base MJCF with ``mujoco.MjSpec``, compile.

Geometry of a ``length`` / ``length_scale`` parameter on a segment geom
(a capsule or cylinder, given by ``fromto`` or by ``pos``/``quat``/``size``):

* the segment's *anchor* is its body's first hinge or ball joint (the body
  origin if it has none), projected onto the segment and clamped to it; for a
  hip or knee at one end, that end stays where it is;
* both ends are moved away from (or towards) the anchor by the scale factor,
  so the length scales and the radius does not;
* every child body (with its joints and subtree), and every other geom or site
  of the body that no length parameter acts on (e.g. a hand on a lower arm),
  moves rigidly with the segment end nearest to it: a child attached at the
  end of the segment stays attached at the new end, at the same offset.

A sphere segment's length is its diameter: its radius is scaled about its
centre. ``radius_scale`` multiplies ``size[0]`` only. Masses and inertias
follow the geometry because the model is compiled again
(``inertiafromgeom``).

Then the robot is placed on the floor: in the spawn pose (the model's
``qpos0`` with the robot's ``init_qpos`` overrides) the root body is moved
vertically so that the lowest point of its collidable geoms is
``spawn_clearance`` above ``z = 0``. A root hung on slide joints (Hopper,
Walker2d) gets its ``z`` slide's ``ref`` moved by the same amount, so
``qpos`` still reads the world height. The *standing height* is the root's
height in that pose; :attr:`MorphedDesign.height_ratio` compares it with the
default design's and scales the robot's ``height_scaled`` kwargs.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from ecode.envs.failure import DesignFailure
from ecode.envs.mujoco.robot import RobotSpec, load_robot

__all__ = ["MorphedDesign", "lowest_point", "morph_design", "robot_geom_ids"]

_HINGE_OR_BALL = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_BALL)
_AXIS_GEOMS = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER)
_SPHERE, _CAPSULE, _CYLINDER, _BOX, _ELLIPSOID = (
    int(t)
    for t in (
        mujoco.mjtGeom.mjGEOM_SPHERE,
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        mujoco.mjtGeom.mjGEOM_BOX,
        mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    )
)
_Z = np.array([0.0, 0.0, 1.0])

# per robot, by identity: [robot, parsed and checked base spec, default standing height]
_CACHE: dict[int, list] = {}


@dataclass(frozen=True, eq=False)
class MorphedDesign:
    """The compiled model of one design and how it spawns.

    Args:
        robot (RobotSpec): the robot.
        design (tuple of float): the design, own units.
        spec (mujoco.MjSpec): the edited spec (compiled).
        model (mujoco.MjModel): the compiled model.
        init_qpos (numpy.ndarray): spawn pose (``qpos0`` plus the robot's
            ``init_qpos`` overrides), on the floor.
        standing_height (float): height of the root body in the spawn pose.
        height_ratio (float): ``standing_height`` over the default design's.

    Examples:
        >>> m = morph_design("hopper", [0.5, 2.0])
        >>> round(m.height_ratio, 3) < 1.0, m.model.nu
        (True, 3)
    """

    robot: RobotSpec
    design: tuple[float, ...]
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    init_qpos: np.ndarray
    standing_height: float
    height_ratio: float

    def as_dict(self) -> dict[str, float]:
        """``{parameter name: value}`` of the design."""
        return dict(zip(self.robot.design_space.names, self.design))

    def gym_kwargs(self, overrides=None) -> dict:
        """The gymnasium kwargs of this design: the robot's ``env_kwargs`` and
        its ``height_scaled`` ranges times :attr:`height_ratio`.

        Args:
            overrides (mapping, optional): user kwargs; a ``height_scaled`` key
                given here replaces the default-design value and is scaled too.
        """
        kwargs = {**self.robot.env_kwargs, **dict(overrides or {})}
        for key, base in self.robot.height_scaled.items():
            low, high = kwargs.get(key, base)
            kwargs[key] = (float(low) * self.height_ratio, float(high) * self.height_ratio)
        return kwargs

    def to_xml(self) -> str:
        """The compiled model as MJCF text (``MjSpec.to_xml``; 6 significant digits)."""
        return self.spec.to_xml()


# ---------------------------------------------------------------------- geometry helpers
def _unit_quat(q) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q)


def _orientation(spec: mujoco.MjSpec, element) -> np.ndarray:
    """Unit quaternion of a geom/body/site, whichever way its XML gave the orientation."""
    if element.alt.type == mujoco.mjtOrientation.mjORIENTATION_QUAT:
        return _unit_quat(element.quat)
    quat = spec.resolve_orientation(
        degree=spec.compiler.degree, sequence=spec.compiler.eulerseq, orientation=element.alt
    )
    return _unit_quat(quat)


def _rotate(quat: np.ndarray, vec) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=np.float64), quat)
    return out


def _has_fromto(geom) -> bool:
    return not math.isnan(geom.fromto[0])


def _segment_ends(spec, geom) -> tuple[np.ndarray, np.ndarray] | None:
    """The two ends of a capsule/cylinder's axis in its body frame (None for a sphere)."""
    if geom.type == mujoco.mjtGeom.mjGEOM_SPHERE:
        return None
    if _has_fromto(geom):
        ft = np.array(geom.fromto, dtype=np.float64)
        return ft[:3].copy(), ft[3:].copy()
    axis = _rotate(_orientation(spec, geom), _Z)
    centre = np.array(geom.pos, dtype=np.float64)
    half = float(geom.size[1])
    return centre - half * axis, centre + half * axis


def _first_pivot(body):
    for joint in body.joints:
        if joint.type in _HINGE_OR_BALL:
            return joint
    return None


def _anchor(body, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    joint = _first_pivot(body)
    point = np.zeros(3) if joint is None else np.array(joint.pos, dtype=np.float64)
    ab = b - a
    t = float(np.dot(point - a, ab) / max(np.dot(ab, ab), 1e-300))
    return a + min(max(t, 0.0), 1.0) * ab


def _attachment(spec, child) -> np.ndarray:
    """Where a child body hangs from its parent: its pivot joint, else its origin (parent frame)."""
    pos = np.array(child.pos, dtype=np.float64)
    joint = _first_pivot(child)
    if joint is None:
        return pos
    return pos + _rotate(_orientation(spec, child), joint.pos)


def _shift_geom(geom, delta: np.ndarray) -> None:
    if _has_fromto(geom):
        ft = np.array(geom.fromto, dtype=np.float64)
        geom.fromto = np.concatenate([ft[:3] + delta, ft[3:] + delta])
    else:
        geom.pos = np.array(geom.pos, dtype=np.float64) + delta


def _geom_centre(spec, geom) -> np.ndarray:
    if _has_fromto(geom):
        ft = np.array(geom.fromto, dtype=np.float64)
        return 0.5 * (ft[:3] + ft[3:])
    return np.array(geom.pos, dtype=np.float64)


def _stretch(spec: mujoco.MjSpec, geom, factor: float, segment_names: frozenset) -> None:
    """Scales a segment's length by ``factor`` about its anchor; children follow its ends."""
    ends = _segment_ends(spec, geom)
    if ends is None:  # sphere: its length is its diameter
        geom.size[0] = geom.size[0] * factor
        return
    a, b = ends
    body = geom.parent
    anchor = _anchor(body, a, b)
    new_a = anchor + factor * (a - anchor)
    new_b = anchor + factor * (b - anchor)
    if _has_fromto(geom):
        geom.fromto = np.concatenate([new_a, new_b])
    else:
        geom.pos = 0.5 * (new_a + new_b)
        geom.size[1] = geom.size[1] * factor
    moves = (new_a - a, new_b - b)

    def follow(point: np.ndarray) -> np.ndarray:
        return moves[0] if np.linalg.norm(point - a) < np.linalg.norm(point - b) else moves[1]

    for child in body.bodies:
        child.pos = np.array(child.pos, dtype=np.float64) + follow(_attachment(spec, child))
    for other in body.geoms:
        if other != geom and other.name not in segment_names:
            _shift_geom(other, follow(_geom_centre(spec, other)))
    for site in body.sites:
        site.pos = np.array(site.pos, dtype=np.float64) + follow(np.array(site.pos, dtype=np.float64))


def robot_geom_ids(model: mujoco.MjModel, root_body: int) -> np.ndarray:
    """Ids of the collidable geoms (contype or conaffinity set) in the tree of ``root_body``."""
    ids = np.arange(model.ngeom)
    in_tree = model.body_rootid[model.geom_bodyid] == root_body
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    return ids[in_tree & collides]


def lowest_point(model: mujoco.MjModel, data: mujoco.MjData, geom_ids) -> float:
    """Lowest world ``z`` of the given geoms (after ``mj_kinematics``), from their exact shapes.

    Spheres, capsules, cylinders, boxes and ellipsoids are exact; other
    shapes use their bounding sphere.
    """
    lowest = math.inf
    for g in geom_ids:
        centre = data.geom_xpos[g]
        rot = data.geom_xmat[g].reshape(3, 3)
        size = model.geom_size[g]
        kind = int(model.geom_type[g])
        if kind == _SPHERE:
            z = centre[2] - size[0]
        elif kind in (_CAPSULE, _CYLINDER):
            axis_z = rot[2, 2]
            reach = abs(axis_z) * size[1]
            if kind == _CAPSULE:
                z = centre[2] - reach - size[0]
            else:
                z = centre[2] - reach - size[0] * math.sqrt(max(0.0, 1.0 - axis_z**2))
        elif kind == _BOX:
            z = centre[2] - float(np.abs(rot[2]) @ size)
        elif kind == _ELLIPSOID:
            z = centre[2] - float(np.sqrt(np.sum((rot[2] * size) ** 2)))
        else:
            z = centre[2] - model.geom_rbound[g]
        lowest = min(lowest, float(z))
    return lowest


# ---------------------------------------------------------------------- base spec
def _check_robot(robot: RobotSpec, spec: mujoco.MjSpec) -> None:
    """Config errors (missing names, unsupported geoms) as one-line ValueErrors."""
    src = robot.base_xml
    if spec.body(robot.root_body) is None:
        raise ValueError(f"robot {robot.name!r}: root_body {robot.root_body!r} is not a body of {src}")
    for name in robot.remove:
        if spec.geom(name) is None:
            raise ValueError(f"robot {robot.name!r}: remove geom {name!r} is not a geom of {src}")
    for p in robot.parameters:
        for name in p.geoms:
            geom = spec.geom(name)
            if geom is None:
                raise ValueError(f"robot {robot.name!r}: geom {name!r} of parameter {p.name!r} is not a geom of {src}")
            if p.kind != "radius_scale" and geom.type not in (*_AXIS_GEOMS, mujoco.mjtGeom.mjGEOM_SPHERE):
                raise ValueError(
                    f"robot {robot.name!r}: geom {name!r} of parameter {p.name!r} has type "
                    f"{geom.type.name}: length parameters need a capsule, cylinder or sphere"
                )
    for joint in robot.init_qpos:
        j = spec.joint(joint)
        if j is None or j.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ValueError(f"robot {robot.name!r}: init_qpos joint {joint!r} is not a hinge or slide joint of {src}")


def _cached(robot: RobotSpec) -> list:
    """``[robot, base spec, default height or None]``; the base spec is parsed,
    checked and has ``remove`` applied, once per robot and process."""
    entry = _CACHE.get(id(robot))
    if entry is None or entry[0] is not robot:
        spec = mujoco.MjSpec.from_file(robot.base_xml)
        _check_robot(robot, spec)
        for name in robot.remove:
            spec.delete(spec.geom(name).parent)
        entry = _CACHE[id(robot)] = [robot, spec, None]
    return entry


# ---------------------------------------------------------------------- morphing
def _compile(spec: mujoco.MjSpec, robot: RobotSpec, design) -> mujoco.MjModel:
    try:
        with warnings.catch_warnings():
            # gymnasium's half_cheetah.xml sets the total mass; it is compiled as gymnasium compiles it, so that
            # the default design is gymnasium's body, and the warning would repeat for every design
            warnings.filterwarnings("ignore", message="compiler attribute 'settotalmass' is deprecated")
            return spec.compile()
    except Exception as err:  # mujoco reports compile errors as ValueError
        raise DesignFailure(robot.name, robot.as_dict(design), f"the model does not compile: {err}") from err


def _spawn_pose(robot: RobotSpec, model: mujoco.MjModel) -> np.ndarray:
    qpos = model.qpos0.copy()
    for joint, value in robot.init_qpos.items():
        qpos[model.jnt_qposadr[model.joint(joint).id]] = value
    return qpos


def _raise_root(spec: mujoco.MjSpec, robot: RobotSpec, dz: float) -> None:
    root = spec.body(robot.root_body)
    root.pos = np.array(root.pos, dtype=np.float64) + np.array([0.0, 0.0, dz])
    for joint in root.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_SLIDE:
            continue
        # keep a slide's anchor where it was in the world, and a vertical slide's
        # qpos equal to the world height of the root
        joint.pos = np.array(joint.pos, dtype=np.float64) - np.array([0.0, 0.0, dz])
        axis = np.asarray(joint.axis, dtype=np.float64)
        axis = axis / np.linalg.norm(axis)
        if abs(abs(axis[2]) - 1.0) < 1e-12:
            joint.ref = joint.ref + dz * axis[2]


def _place(spec, model, robot, design) -> tuple[mujoco.MjModel, np.ndarray, float]:
    """Moves the root so the spawn pose touches the floor; returns (model, init_qpos, height)."""
    root = model.body(robot.root_body).id
    data = mujoco.MjData(model)
    data.qpos[:] = _spawn_pose(robot, model)
    mujoco.mj_kinematics(model, data)
    dz = robot.spawn_clearance - lowest_point(model, data, robot_geom_ids(model, root))
    _raise_root(spec, robot, dz)
    model = _compile(spec, robot, design)
    data = mujoco.MjData(model)
    data.qpos[:] = init_qpos = _spawn_pose(robot, model)
    mujoco.mj_kinematics(model, data)
    return model, init_qpos, float(data.xpos[root][2])


def _default_height(robot: RobotSpec) -> float:
    entry = _cached(robot)
    if entry[2] is None:
        entry[2] = _morph(robot, robot.design_space.default)[3]
    return entry[2]


def _morph(robot: RobotSpec, design: tuple[float, ...]):
    spec = _cached(robot)[1].copy()
    segments = frozenset(name for p in robot.parameters if p.kind != "radius_scale" for name in p.geoms)
    for p, value in zip(robot.parameters, design):
        factor = p.factor(value)
        for name in p.geoms:
            geom = spec.geom(name)
            if p.kind == "radius_scale":
                geom.size[0] = geom.size[0] * factor
            else:
                _stretch(spec, geom, factor, segments)
    model = _compile(spec, robot, design)
    model, init_qpos, height = _place(spec, model, robot, design)
    return spec, model, init_qpos, height


def morph_design(robot, design=None) -> MorphedDesign:
    """Builds and compiles the model of one design, standing on the floor.

    Args:
        robot (RobotSpec or str): a robot or a bundled robot's name.
        design (tensor or sequence, optional): one design ``[dim]``, own units,
            validated with the robot's :class:`~ecode.envs.DesignSpace`;
            ``None`` is the default design.

    Returns:
        a :class:`MorphedDesign`.

    Raises:
        ValueError: the design has the wrong length or leaves the box.
        DesignFailure: the model of the design does not compile.
    """
    robot = load_robot(robot)
    space = robot.design_space
    theta = space.validate(space.default if design is None else design, torch.float64)
    if theta.ndim != 1:
        raise ValueError(f"design shape {list(theta.shape)} is invalid for one model: expected [{space.dim}]")
    values = tuple(float(v) for v in theta.tolist())
    spec, model, init_qpos, height = _morph(robot, values)
    default = _default_height(robot)
    return MorphedDesign(
        robot=robot,
        design=values,
        spec=spec,
        model=model,
        init_qpos=init_qpos,
        standing_height=height,
        height_ratio=height / default,
    )

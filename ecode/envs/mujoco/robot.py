"""Robot definitions: which parts of a MuJoCo model a design changes, read from YAML.

A robot file (``robots/<name>.yaml`` beside this module; copy one to define a
new robot) holds::

    name: hopper                 # env name
    env_id: Hopper-v5            # the gymnasium env class that simulates it
    base_xml: hopper.xml         # a gymnasium asset name, or a path (relative to the YAML file)
    root_body: torso             # the body raised or lowered so the robot spawns on the floor
    height_scaled:               # gymnasium kwargs scaled by standing height / default standing height
      healthy_z_range: [0.7, .inf]
    parameters:
      - {name: leg_length, kind: length_scale, low: 0.25, high: 4.0, default: 1.0, geoms: [leg_geom]}

and optionally ``max_episode_steps`` (default: the gymnasium spec's),
``spawn_clearance`` (gap between the lowest point and the floor, default 0),
``init_qpos`` (spawn-pose overrides, ``{joint: value}``), ``env_kwargs``
(other gymnasium kwargs), ``remove`` (geoms whose bodies, with their subtree,
joints and actuators, are deleted) and ``description``.

Parameter kinds (see :mod:`ecode.envs.mujoco.morph` for the geometry):

* ``length_scale``: the listed segments' lengths are multiplied by the value;
* ``length``: an absolute extent; the segments are stretched by
  ``value / reference``, where ``reference`` is the extent the base XML has
  (defaults to the parameter's ``default``, so the default reproduces the XML);
* ``radius_scale``: the listed geoms' radii (``size[0]``) are multiplied by the value.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ecode.envs.design_space import DesignParameter, DesignSpace

__all__ = [
    "BUNDLED_ROBOTS",
    "KINDS",
    "MorphParameter",
    "RobotSpec",
    "load_robot",
    "register_robot",
    "robot_names",
]

#: Parameter kinds understood by the morphing code.
KINDS = ("length_scale", "length", "radius_scale")
#: Robots shipped in ``ecode/envs/mujoco/robots`` (their file stem is their env name).
BUNDLED_ROBOTS = ("ant", "ant_broken", "half_cheetah", "hopper", "humanoid", "max_humanoid", "swimmer", "walker2d")

ROBOTS_DIR = Path(__file__).with_name("robots")
_ROBOT_KEYS = {
    "name",
    "description",
    "env_id",
    "base_xml",
    "root_body",
    "max_episode_steps",
    "spawn_clearance",
    "init_qpos",
    "height_scaled",
    "env_kwargs",
    "remove",
    "parameters",
}
_REQUIRED_ROBOT_KEYS = ("name", "env_id", "base_xml", "root_body", "parameters")
_PARAM_KEYS = {"name", "kind", "low", "high", "default", "geoms", "reference"}
_REQUIRED_PARAM_KEYS = ("name", "kind", "low", "high", "default", "geoms")
_LOADED: dict[str, RobotSpec] = {}


def _str_tuple(value, what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, Sequence) or not value or not all(isinstance(v, str) and v for v in value):
        raise ValueError(f"{what} {value!r} is invalid: expected a non-empty list of names")
    return tuple(value)


@dataclass(frozen=True)
class MorphParameter:
    """One design parameter and the geoms it acts on.

    Args:
        name (str): parameter name (a :class:`~ecode.envs.DesignParameter` name).
        kind (str): ``"length_scale"``, ``"length"`` or ``"radius_scale"``.
        low (float): smallest value.
        high (float): largest value.
        default (float): nominal value.
        geoms (sequence of str): names of the geoms (segments) it changes.
        reference (float, optional): for ``kind="length"`` only: the extent
            the base XML has; the segments are stretched by
            ``value / reference``. Defaults to ``default``.

    Examples:
        >>> p = MorphParameter("leg_1_lower", "length", 0.1, 0.5, 0.4, ["left_ankle_geom"])
        >>> p.factor(0.2)
        0.5
    """

    name: str
    kind: str
    low: float
    high: float
    default: float
    geoms: tuple[str, ...]
    reference: float | None = None

    def __post_init__(self) -> None:
        bounds = DesignParameter(self.name, self.low, self.high, self.default)
        for key in ("low", "high", "default"):
            object.__setattr__(self, key, getattr(bounds, key))
        if self.kind not in KINDS:
            raise ValueError(f"parameter {self.name!r}: kind {self.kind!r} is invalid: choose from {', '.join(KINDS)}")
        object.__setattr__(self, "geoms", _str_tuple(self.geoms, f"parameter {self.name!r}: geoms"))
        if self.reference is not None and self.kind != "length":
            raise ValueError(f"parameter {self.name!r}: reference is only allowed for kind 'length', not {self.kind!r}")
        if self.kind == "length":
            ref = self.default if self.reference is None else self.reference
            try:
                ref = float(ref)
            except (TypeError, ValueError):
                ref = math.nan
            if not (math.isfinite(ref) and ref > 0):
                raise ValueError(f"parameter {self.name!r}: reference {self.reference!r} is invalid: must be > 0")
            object.__setattr__(self, "reference", ref)
        if self.kind != "length" and self.low <= 0:
            raise ValueError(
                f"parameter {self.name!r}: low {self.low} is invalid for kind {self.kind!r}: scale factors must be > 0"
            )

    @property
    def design_parameter(self) -> DesignParameter:
        """The parameter's bounds as a :class:`~ecode.envs.DesignParameter`."""
        return DesignParameter(self.name, self.low, self.high, self.default)

    def factor(self, value: float) -> float:
        """The scale factor a value applies (``value / reference`` for ``kind="length"``)."""
        return float(value) / self.reference if self.kind == "length" else float(value)


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """A designable MuJoCo robot: base model, gymnasium env and design parameters.

    Usually read from YAML with :meth:`from_yaml` or :func:`load_robot`; see
    the module docstring for the file format.

    Args:
        name (str): env name (also the label of its design space).
        env_id (str): gymnasium id of the env class that simulates it, e.g.
            ``"Hopper-v5"``.
        base_xml (str): path of the base MJCF file.
        root_body (str): the body moved vertically so the robot spawns on the floor.
        parameters (sequence of MorphParameter): the design parameters, in order.
        max_episode_steps (int, optional): truncation horizon; ``None`` uses the
            gymnasium spec's (1000 for the locomotion envs).
        spawn_clearance (float): height of the lowest point above the floor at spawn.
        init_qpos (mapping): spawn-pose overrides ``{joint name: qpos value}``.
        height_scaled (mapping): gymnasium kwargs ``{name: (low, high)}``, given
            for the default design and multiplied by standing height / default
            standing height (e.g. ``healthy_z_range``).
        env_kwargs (mapping): other gymnasium kwargs.
        remove (sequence of str): geoms whose bodies are deleted with their subtree.
        description (str): free text.
        source (str, optional): the YAML file it came from.

    Examples:
        >>> robot = load_robot("hopper")
        >>> robot.env_id, robot.design_space.names
        ('Hopper-v5', ('leg_length', 'foot_length'))
    """

    name: str
    env_id: str
    base_xml: str
    root_body: str
    parameters: tuple[MorphParameter, ...]
    max_episode_steps: int | None = None
    spawn_clearance: float = 0.0
    init_qpos: Mapping[str, float] = field(default_factory=dict)
    height_scaled: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    env_kwargs: Mapping[str, object] = field(default_factory=dict)
    remove: tuple[str, ...] = ()
    description: str = ""
    source: str | None = None

    def __post_init__(self) -> None:
        for key in ("name", "env_id", "base_xml", "root_body"):
            value = getattr(self, key)
            if not isinstance(value, str) or not value:
                raise ValueError(f"robot {key} {value!r} is invalid: must be a non-empty string")
        if not os.path.isfile(self.base_xml):
            raise ValueError(f"robot {self.name!r}: base_xml {self.base_xml!r} is not a file")
        params = tuple(self.parameters)
        if not params or not all(isinstance(p, MorphParameter) for p in params):
            raise ValueError(
                f"robot {self.name!r}: parameters {self.parameters!r} are invalid: expected a "
                "non-empty list of MorphParameter"
            )
        object.__setattr__(self, "parameters", params)
        steps = self.max_episode_steps
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
            raise ValueError(f"robot {self.name!r}: max_episode_steps={steps!r} is invalid: must be an integer >= 1")
        clearance = float(self.spawn_clearance)
        if not (math.isfinite(clearance) and clearance >= 0):
            raise ValueError(f"robot {self.name!r}: spawn_clearance={self.spawn_clearance!r} is invalid: must be >= 0")
        object.__setattr__(self, "spawn_clearance", clearance)
        object.__setattr__(self, "init_qpos", {str(k): float(v) for k, v in dict(self.init_qpos).items()})
        scaled = {}
        for key, value in dict(self.height_scaled).items():
            if not (isinstance(value, Sequence) and len(value) == 2):
                raise ValueError(f"robot {self.name!r}: height_scaled {key}={value!r} is invalid: expected [low, high]")
            scaled[str(key)] = (float(value[0]), float(value[1]))
        object.__setattr__(self, "height_scaled", scaled)
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))
        for key in ("xml_file", *scaled):
            if key in self.env_kwargs:
                raise ValueError(f"robot {self.name!r}: env_kwargs may not set {key!r}: it is derived from the design")
        object.__setattr__(self, "remove", tuple(self.remove))
        # the design space, built once (it validates names and bounds)
        space = DesignSpace([p.design_parameter for p in params], name=self.name)
        object.__setattr__(self, "_space", space)

    @property
    def design_space(self) -> DesignSpace:
        """The :class:`~ecode.envs.DesignSpace` of the parameters, in order."""
        return self._space

    @classmethod
    def from_dict(cls, spec: Mapping, *, base_dir: str | os.PathLike | None = None, source=None) -> RobotSpec:
        """Builds a robot from a mapping with the YAML file's keys.

        Args:
            spec (mapping): the robot definition.

        Keyword Args:
            base_dir (path, optional): directory that relative ``base_xml``
                paths are resolved against. Defaults to the working directory.
            source (str, optional): where the definition came from (for messages).
        """
        if not isinstance(spec, Mapping):
            raise ValueError(f"robot definition {spec!r} is invalid: expected a mapping")
        label = spec.get("name", source)
        unknown = sorted(str(k) for k in spec if k not in _ROBOT_KEYS)
        if unknown:
            raise ValueError(f"robot {label!r}: unknown keys {unknown}: allowed are {', '.join(sorted(_ROBOT_KEYS))}")
        missing = [k for k in _REQUIRED_ROBOT_KEYS if k not in spec]
        if missing:
            raise ValueError(f"robot {label!r}: missing keys {missing}")
        raw_params = spec["parameters"]
        if not isinstance(raw_params, Sequence) or isinstance(raw_params, str):
            raise ValueError(f"robot {label!r}: parameters {raw_params!r} are invalid: expected a list of mappings")
        params = []
        for raw in raw_params:
            if not isinstance(raw, Mapping):
                raise ValueError(f"robot {label!r}: parameter {raw!r} is invalid: expected a mapping")
            bad = sorted(str(k) for k in raw if k not in _PARAM_KEYS)
            if bad:
                raise ValueError(
                    f"robot {label!r}: parameter {raw.get('name')!r} has unknown keys {bad}: "
                    f"allowed are {', '.join(sorted(_PARAM_KEYS))}"
                )
            lacking = [k for k in _REQUIRED_PARAM_KEYS if k not in raw]
            if lacking:
                raise ValueError(f"robot {label!r}: parameter {raw.get('name')!r} is missing keys {lacking}")
            params.append(MorphParameter(**raw))
        remove = spec.get("remove") or ()
        if remove:
            remove = _str_tuple(remove, f"robot {label!r}: remove")
        return cls(
            name=spec["name"],
            env_id=spec["env_id"],
            base_xml=resolve_xml(spec["base_xml"], base_dir),
            root_body=spec["root_body"],
            parameters=params,
            max_episode_steps=spec.get("max_episode_steps"),
            spawn_clearance=spec.get("spawn_clearance", 0.0),
            init_qpos=spec.get("init_qpos") or {},
            height_scaled=spec.get("height_scaled") or {},
            env_kwargs=spec.get("env_kwargs") or {},
            remove=remove,
            description=str(spec.get("description") or ""),
            source=None if source is None else str(source),
        )

    @classmethod
    def from_yaml(cls, path: str | os.PathLike) -> RobotSpec:
        """Reads a robot file (see the module docstring for its keys)."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"robot file {str(path)!r} does not exist")
        with path.open() as f:
            spec = yaml.safe_load(f)
        return cls.from_dict(spec, base_dir=path.parent, source=path)

    def as_dict(self, design) -> dict[str, float]:
        """``{parameter name: value}`` of one design (own units)."""
        return self.design_space.as_dict(design)

    def __repr__(self) -> str:
        return f"RobotSpec(name={self.name!r}, env_id={self.env_id!r}, dim={len(self.parameters)})"


def resolve_xml(base_xml: str, base_dir=None) -> str:
    """Absolute path of ``base_xml``: a gymnasium asset name (``"hopper.xml"``) or a path.

    A bare file name is looked up first in ``base_dir`` and then among
    gymnasium's MuJoCo assets; a name with a directory part is a path,
    relative to ``base_dir`` (or the working directory).
    """
    if not isinstance(base_xml, str) or not base_xml:
        raise ValueError(f"base_xml {base_xml!r} is invalid: expected a file name or path")
    path = Path(base_xml).expanduser()
    if path.is_absolute():
        return str(path)
    local = Path(base_dir or ".") / path
    if local.is_file() or len(path.parts) > 1:
        return str(local.resolve())
    import gymnasium.envs.mujoco as gym_mujoco

    return str(Path(gym_mujoco.__file__).with_name("assets") / path)


def load_robot(robot) -> RobotSpec:
    """A robot by bundled or registered name, YAML path, or :class:`RobotSpec` (returned as is).

    Bundled robots (:data:`BUNDLED_ROBOTS`) are read once per process.

    Examples:
        >>> load_robot("ant").design_space.dim
        12
    """
    if isinstance(robot, RobotSpec):
        return robot
    if isinstance(robot, os.PathLike) or (isinstance(robot, str) and robot.endswith((".yaml", ".yml"))):
        return RobotSpec.from_yaml(robot)
    if isinstance(robot, str):
        if robot not in _LOADED and robot in BUNDLED_ROBOTS:
            _LOADED[robot] = RobotSpec.from_yaml(ROBOTS_DIR / f"{robot}.yaml")
        if robot in _LOADED:
            return _LOADED[robot]
    raise ValueError(f"unknown robot {robot!r}: choose from {', '.join(robot_names())} or give a robot YAML path")


def robot_names() -> tuple[str, ...]:
    """Names :func:`load_robot` knows: the bundled robots and the registered ones, sorted.

    Examples:
        >>> "hopper" in robot_names(), "cartpole" in robot_names()
        (True, False)
    """
    return tuple(sorted(set(BUNDLED_ROBOTS) | set(_LOADED)))


def register_robot(robot, name: str | None = None, *, overwrite: bool = False) -> RobotSpec:
    """Registers a robot so that :func:`~ecode.envs.make_env` builds it by name.

    Args:
        robot (RobotSpec, str or path): a robot, a robot YAML path or a
            bundled robot's name.
        name (str, optional): env name; defaults to the robot's ``name``.

    Keyword Args:
        overwrite (bool): allow replacing an existing env of that name.

    Returns:
        the registered :class:`RobotSpec`.
    """
    from ecode.envs.registry import register_env, robot_factory

    spec = load_robot(robot)
    name = spec.name if name is None else name
    register_env(name, robot_factory(spec), spec.design_space, overwrite=overwrite)
    _LOADED[name] = spec
    return spec

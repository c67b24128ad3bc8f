"""Writes a design's compiled MuJoCo model to an MJCF file (the best-design artefact)."""

from __future__ import annotations

import os
from pathlib import Path

from ecode.envs.mujoco.morph import morph_design
from ecode.envs.mujoco.robot import load_robot

__all__ = ["export_design_xml"]


def export_design_xml(name, design, path: str | os.PathLike) -> Path:
    """Writes the compiled model of ``design`` (standing on the floor) as MJCF.

    The file is ``MjSpec.to_xml()`` of the morphed spec: it loads with
    ``mujoco.MjModel.from_xml_path`` and needs no other file (the bundled
    robots use builtin textures only). Numbers are written with 6
    significant digits.

    Args:
        name (str or RobotSpec): a MuJoCo env / robot name (``"hopper"``,
            ``"ant_broken"``, ... or one added with
            :func:`~ecode.envs.mujoco.register_robot`), a robot YAML path or a
            :class:`~ecode.envs.mujoco.RobotSpec`.
        design (tensor or sequence): one design ``[dim]``, own units.
        path (str or path): the file to write; parent directories are created.

    Returns:
        the path written.

    Raises:
        ValueError: unknown robot, or a design of the wrong length or outside the box.
        DesignFailure: the design's model does not compile.

    Examples:
        >>> import tempfile, mujoco
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     out = export_design_xml("hopper", [2.0, 1.0], f"{tmp}/best_design.xml")
        ...     mujoco.MjModel.from_xml_path(str(out)).nu
        3
    """
    morphed = morph_design(load_robot(name), design)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(morphed.to_xml())
    return path

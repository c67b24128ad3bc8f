"""ecode: co-design of robot bodies and controllers (ECoDe) as TorchRL components.

The public API lives in three sub-packages:

* :mod:`ecode.envs` — ``DesignSpace``, the ``DesignConditioning`` transform,
  design-conditioned envs and the ``make_env`` registry;
* :mod:`ecode.upn` — the Universal Policy Network and its PPO trainer;
* :mod:`ecode.schedulers` — ``hyperband_brackets`` and the ``RandomSearch``,
  ``HyperBand`` and ``ECoDe`` schedulers (pure search logic, no RL).
"""

import importlib
import os
import sys


def headless_gl(platform: str, environ: dict) -> str | None:
    """The ``MUJOCO_GL`` value to set before MuJoCo is imported, or None to leave it alone.

    Only Linux without a display needs one: there MuJoCo's default (GLFW) cannot open a window, and the
    headless EGL renderer is what ``python -m ecode.render`` needs. macOS and Windows render with their own
    backends, and MuJoCo refuses ``egl`` there.

    Examples:
        >>> headless_gl("linux", {}), headless_gl("linux", {"DISPLAY": ":0"}), headless_gl("darwin", {})
        ('egl', None, None)
    """
    if (
        platform.startswith("linux")
        and "MUJOCO_GL" not in environ
        and not environ.get("DISPLAY")
        and not environ.get("WAYLAND_DISPLAY")
    ):
        return "egl"
    return None


# MuJoCo reads MUJOCO_GL once, when it is first imported (TorchRL imports it with torchrl.envs).
if (_gl := headless_gl(sys.platform, os.environ)) is not None:
    os.environ["MUJOCO_GL"] = _gl

# Lazy exports, so that `import ecode.schedulers` stays free of torch.
_EXPORTS = {
    "DesignConditioning": "ecode.envs",
    "DesignSpace": "ecode.envs",
    "get_design_space": "ecode.envs",
    "make_env": "ecode.envs",
    "register_env": "ecode.envs",
    "DesignFailure": "ecode.envs",
    "register_robot": "ecode.envs",
    "steps_per_unit": "ecode.schedulers",
    "ECoDe": "ecode.schedulers",
    "HyperBand": "ecode.schedulers",
    "RandomSearch": "ecode.schedulers",
    "hyperband_brackets": "ecode.schedulers",
    "PPOConfig": "ecode.upn",
    "PPOTrainer": "ecode.upn",
    "make_upn": "ecode.upn",
    "FastCollector": "ecode.upn",
    "UPNSampler": "ecode.upn",
    "run": "ecode.api",
    "RunResult": "ecode.api",
    "load_result": "ecode.api",
    "compose": "ecode.config",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'ecode' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"

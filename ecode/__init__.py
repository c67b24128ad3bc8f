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

# MuJoCo reads MUJOCO_GL once, when it is first imported (TorchRL imports it with torchrl.envs):
# without a display, pick the headless EGL renderer that `python -m ecode.render` needs.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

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
}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'ecode' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"

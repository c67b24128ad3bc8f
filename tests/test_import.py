"""`import ecode` on every platform: MUJOCO_GL is set only where MuJoCo needs a headless renderer."""

import subprocess
import sys

import pytest

from ecode import headless_gl

# Runs `import ecode` with sys.platform replaced (the standard library cannot import other modules under a false
# platform, so it is restored after), then imports MuJoCo and the envs as the user's next line would.
PROBE = """
import os, sys
real, sys.platform = sys.platform, {platform!r}
import ecode
sys.platform = real
import mujoco, ecode.envs
print(os.environ.get("MUJOCO_GL", "<unset>"))
"""


@pytest.mark.parametrize(
    ("platform", "env", "expected"),
    [
        ("linux", {}, "egl"),
        ("linux", {"DISPLAY": ":0"}, None),
        ("linux", {"MUJOCO_GL": "osmesa"}, None),
        ("darwin", {}, None),
        ("win32", {}, None),
    ],
)
def test_headless_gl_only_on_linux_without_a_display(platform, env, expected):
    assert headless_gl(platform, env) == expected


@pytest.mark.parametrize("platform", ["darwin", "win32"])
def test_import_ecode_under_a_simulated_macos_and_windows_leaves_mujoco_gl_unset(platform):
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(platform=platform)], env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "<unset>"

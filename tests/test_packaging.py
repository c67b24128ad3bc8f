"""The package as a user installs it: declared bounds hold, and a built wheel runs `ecode-train`."""

import json
import subprocess
import sys
import sysconfig
import venv
from importlib.metadata import requires, version
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from tests.cli import ROOT, TINY

#: ecode's own requirements as installed (pyproject.toml's dependencies, without the extras)
REQUIREMENTS = [Requirement(r) for r in requires("ecode") if "extra ==" not in r]


@pytest.mark.parametrize("package", ["mujoco", "gymnasium", "torchrl", "tensordict", "hydra-core", "omegaconf"])
def test_the_installed_versions_are_inside_the_declared_bounds(package):
    """The parity and config tests ran on these versions: a release outside the bound is untested."""
    requirement = next(r for r in REQUIREMENTS if r.name == package)
    assert requirement.specifier, f"{package} has no version bound"
    assert requirement.specifier.contains(version(package)), (package, version(package), str(requirement))


def test_the_version_has_one_source():
    import ecode

    assert version("ecode") == ecode.__version__
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()


@pytest.mark.slow
def test_a_wheel_installs_and_its_console_script_runs_a_search(tmp_path):
    wheels = tmp_path / "wheels"
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels), str(ROOT)],
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stderr
    (wheel,) = wheels.glob("ecode-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    installed = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], capture_output=True, text=True
    )
    assert installed.returncode == 0, installed.stderr
    # the dependencies from this environment's site-packages (a path entry runs no .pth file, so the
    # repository's editable install stays out), ecode from the wheel
    env = {"PYTHONPATH": sysconfig.get_paths()["purelib"], "PATH": f"{env_dir / 'bin'}:/usr/bin:/bin"}
    where = subprocess.run(
        [str(python), "-c", "import ecode; print(ecode.__file__)"],
        env=env,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert where.returncode == 0 and str(env_dir) in where.stdout, where.stdout + where.stderr
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [str(env_dir / "bin" / "ecode-train"), f"hydra.run.dir={run_dir}", *TINY],
        env=env,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["n_trials"] == 6 and summary["final_return_mean"] is not None
    for script in ("ecode-report", "ecode-render"):
        helped = subprocess.run([str(env_dir / "bin" / script), "--help"], env=env, capture_output=True, text=True)
        assert helped.returncode == 0 and "usage" in helped.stdout.lower(), helped.stderr
    assert Path(env_dir / "bin" / "ecode-train").exists()

"""Every `Examples:` block in the package's docstrings runs and gives what it shows."""

import doctest
import importlib
import pkgutil

import pytest

import ecode

MODULES = sorted(m.name for m in pkgutil.walk_packages(ecode.__path__, "ecode.") if m.name != "ecode.train")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


@pytest.mark.parametrize("package", ["ecode.envs", "ecode.upn", "ecode.schedulers"])
def test_public_classes_have_examples(package):
    module = importlib.import_module(package)
    classes = [getattr(module, name) for name in module.__all__ if isinstance(getattr(module, name), type)]
    missing = [cls.__name__ for cls in classes if "Examples:" not in (cls.__doc__ or "")]
    assert classes and not missing, missing

"""What a test module needs that a build step makes: skipped with the command that makes it
on a developer's machine, a failure under CI.

Under ``CI=true`` (what ``.ci/run`` and most CI services set) every build product is expected:
``scripts/test.sh`` builds them all before pytest runs, so one that is missing is a broken
build, and a test that skipped over it would go green without checking anything.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

import pytest


def in_ci() -> bool:
    """Whether this run is a CI run (``CI`` set to ``true`` or ``1``)."""
    return os.environ.get("CI", "").lower() in ("true", "1")


def missing(what: str, how: str) -> None:
    """Stops the importing test module: ``what`` is not built; ``how`` builds it.

    Skips the module outside CI; fails it (a collection error) under CI.
    """
    reason = f"{what} not built: run {how}"
    if in_ci():
        pytest.fail(f"{reason} (CI=true: a missing build product is a failure, not a skip)", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


def require_module(name: str, what: str, how: str) -> ModuleType:
    """``importlib.import_module(name)``, or [`missing`] if it cannot be imported."""
    try:
        return importlib.import_module(name)
    except ImportError:
        missing(what, how)
        raise  # unreachable: missing() raises

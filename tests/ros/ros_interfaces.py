"""The ``ftc_interfaces`` message and service types, for the test modules that need them.

``from ros_interfaces import EpisodeStatus`` skips the importing test module when the
interface package is not built into the venv (``scripts/build-interfaces.sh <venv>``), with
the command that builds it as the reason; under ``CI=true`` it fails it instead
(``tests/build_products.py``). A module that runs some tests without the types
(test_talker_service.py) imports ``ftc_interfaces`` itself and marks those that need it.

Not imported by ``ros_harness.py`` (so not by ``conftest.py``): the skip must stop only the
modules that use the types.
"""

from __future__ import annotations

import build_products

try:
    from ftc_interfaces.msg import ActivePolicy, EpisodeStatus, TrainingProgress
    from ftc_interfaces.srv import InjectFault, LoadScenario, ResetEpisode, SwapPolicy
except ImportError:  # interface package not built into this venv
    build_products.missing("ftc_interfaces", "scripts/build-interfaces.sh <venv>")

__all__ = [
    "ActivePolicy",
    "EpisodeStatus",
    "InjectFault",
    "LoadScenario",
    "ResetEpisode",
    "SwapPolicy",
    "TrainingProgress",
]

"""The ``ftc_interfaces`` message and service types, for the test modules that need them.

``from ros_interfaces import EpisodeStatus`` skips the importing test module when the
interface package is not built into the venv (``scripts/build-interfaces.sh <venv>``), with
the command that builds it as the reason. A module that runs some tests without the types
(test_talker_service.py) imports ``ftc_interfaces`` itself and marks those that need it.

Not imported by ``ros_harness.py`` (so not by ``conftest.py``): the skip must stop only the
modules that use the types.
"""

from __future__ import annotations

import pytest

SKIP_REASON = "ftc_interfaces not built: run scripts/build-interfaces.sh"

try:
    from ftc_interfaces.msg import ActivePolicy, EpisodeStatus, TrainingProgress
    from ftc_interfaces.srv import InjectFault, LoadScenario, ResetEpisode, SwapPolicy
except ImportError:  # interface package not built into this venv
    pytest.skip(SKIP_REASON, allow_module_level=True)

__all__ = [
    "ActivePolicy",
    "EpisodeStatus",
    "InjectFault",
    "LoadScenario",
    "ResetEpisode",
    "SwapPolicy",
    "TrainingProgress",
]

"""ftc-core's batched drawer environment for Python (the Rust extension `ftc_env._ftc_env`).

The gymnasium classes over it are in `ftc_gym`, shipped in the same wheel.
"""

# The extension's classes, functions and constants.
from ftc_env._ftc_env import *
from ftc_env._ftc_env import __doc__  # noqa: F401

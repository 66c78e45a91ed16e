#!/usr/bin/env bash
# Builds the `ftc_env` extension module (training/ftc_py) into a Python venv.
#
#   training/build.sh [VENV]        # default: .venv at the repository root
#
# Needs maturin in that venv. The module is a stable-ABI (abi3, ≥ 3.11)
# release build of ftc-core's batched environment.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${1:-$root/.venv}"
if [[ ! -x "$venv/bin/python" ]]; then
    echo "no Python at $venv/bin/python (usage: $0 [VENV])" >&2
    exit 2
fi
export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:$PATH"
cd "$root"
maturin develop --release -m training/ftc_py/Cargo.toml
python -c "import ftc_env; print('ftc_env built:', ftc_env.task_version())"

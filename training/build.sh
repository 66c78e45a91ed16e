#!/usr/bin/env bash
# Builds the `ftc_env` extension module and the `ftc_gym` package (training/ftc_py) into a Python venv.
#
#   training/build.sh [VENV]                     # default: .venv at the repository root; maturin develop
#   training/build.sh VENV --prebuilt LIB.so     # install a cdylib cargo already built (the CI's path)
#
# Needs maturin in that venv. The module is a stable-ABI (abi3, ≥ 3.11) release build of ftc-core's
# batched environment and evaluation. Both ways install it editable: the .so goes beside
# training/ftc_py/python/ftc_env/__init__.py, and the venv finds training/ftc_py/python.
#
# --prebuilt: `maturin develop` builds ftc-py alone, so cargo unifies its dependencies' features for
# ftc-py alone and compiles tract and rapier a second time (~9 min on 2 cores). The workspace build
# (`cargo build --workspace --release --lib ...`, scripts/test.sh) already made the same library with
# the workspace's features; this copies it in instead.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${1:-$root/.venv}"
prebuilt=""
if [[ "${2:-}" == "--prebuilt" ]]; then
    prebuilt="${3:?--prebuilt needs the path of libftc_env.so}"
fi
if [[ ! -x "$venv/bin/python" ]]; then
    echo "no Python at $venv/bin/python (usage: $0 [VENV] [--prebuilt LIB.so])" >&2
    exit 2
fi
export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:$PATH"
cd "$root"
if [[ -n "$prebuilt" ]]; then
    if [[ ! -f "$prebuilt" ]]; then
        echo "--prebuilt $prebuilt: no such file (build it with cargo build --workspace --release --lib)" >&2
        exit 2
    fi
    cp "$prebuilt" training/ftc_py/python/ftc_env/_ftc_env.abi3.so
    site=$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    echo "$root/training/ftc_py/python" > "$site/ftc_env_prebuilt.pth"
else
    maturin develop --release -m training/ftc_py/Cargo.toml
fi
python -c "import ftc_env, ftc_gym; print('ftc_env built:', ftc_env.task_version(), '-', ftc_gym.ENV_ID)"

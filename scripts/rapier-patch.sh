#!/usr/bin/env bash
# Writes third_party/patches/rapier3d-<version>-multibody-mass-matrix.patch:
# the vendored rapier3d's src/ against the crates.io release of the same
# version, from cargo's registry cache (third_party/README.md). Apply it to a
# rapier3d checkout with `patch -p1` (or `git apply`) from the crate's root.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
version=$(sed -n 's/^version = "\(.*\)"/\1/p' third_party/rapier3d/Cargo.toml | head -1)
registry=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/"rapier3d-$version" 2>/dev/null | head -1 || true)
if [ -z "$registry" ]; then
  echo "rapier3d $version is not in cargo's registry cache: run cargo fetch with the [patch] line commented out" >&2
  exit 1
fi
out="third_party/patches/rapier3d-$version-multibody-mass-matrix.patch"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/a" "$tmp/b"
cp -r "$registry/src" "$tmp/a/src"
cp -r third_party/rapier3d/src "$tmp/b/src"
# git diff exits 1 when the trees differ: that is the point.
(cd "$tmp" && git diff --no-index --no-prefix a/src b/src || true) > "$root/$out"
echo "wrote $out ($(grep -c '^diff ' "$root/$out") files)"

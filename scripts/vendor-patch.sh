#!/usr/bin/env bash
# Writes the patch of a vendored crate (third_party/<crate>/) against the
# crates.io release of the same version, from cargo's registry cache
# (third_party/README.md):
#
#   scripts/vendor-patch.sh rapier3d multibody-mass-matrix
#   scripts/vendor-patch.sh ros2-client ros-conformance
#
# writes third_party/patches/<crate>-<version>-<name>.patch, a diff of src/
# (and tests/, if the crate has them) that applies to a checkout of the crate
# with `patch -p1` (or `git apply`) from its root.
set -euo pipefail
[[ $# -eq 2 ]] || { echo "usage: $0 CRATE PATCH-NAME" >&2; exit 2; }
crate=$1
name=$2
cd "$(dirname "$0")/.."
root=$PWD
dir="third_party/$crate"
[[ -f $dir/Cargo.toml ]] || { echo "no vendored crate at $dir" >&2; exit 2; }
version=$(sed -n 's/^version = "\(.*\)"/\1/p' "$dir/Cargo.toml" | head -1)
registry=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/"$crate-$version" 2>/dev/null | head -1 || true)
if [ -z "$registry" ]; then
  echo "$crate $version is not in cargo's registry cache: run cargo fetch with its [patch] line commented out" >&2
  exit 1
fi
out="third_party/patches/$crate-$version-$name.patch"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/a" "$tmp/b"
for part in src tests; do
  [[ -d $registry/$part ]] && cp -r "$registry/$part" "$tmp/a/$part"
  [[ -d $dir/$part ]] && cp -r "$dir/$part" "$tmp/b/$part"
done
# git diff exits 1 when the trees differ: that is the point.
(cd "$tmp" && git diff --no-index --no-prefix a b || true) > "$root/$out"
echo "wrote $out ($(grep -c '^diff ' "$root/$out") files)"

#!/usr/bin/env bash
# Packs MuJoCo 3.17.0 and MJX (CPython 3.12, manylinux x86_64) into .whl/site.tgz for a GPU
# machine that has JAX but no MuJoCo and takes at most 64 MiB of files along: the wheels
# unpacked without MuJoCo's viewer ("experimental"), its Filament renderer and MJX's test data
# (about 10 MB instead of 37). On that machine:
#   mkdir -p /tmp/site && tar xzf .whl/site.tgz -C /tmp/site && export PYTHONPATH=$PWD:/tmp/site
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
grep -qx '/.whl/' .git/info/exclude 2>/dev/null || echo '/.whl/' >> .git/info/exclude
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for pkg in mujoco==3.17.0 mujoco-mjx==3.17.0 trimesh==5.2.5; do
  python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
    --platform any -d "$work/wheels" "$pkg"
done
mkdir -p "$work/site" .whl
for w in "$work"/wheels/*.whl; do (cd "$work/site" && python3 -m zipfile -e "$w" .); done
rm -rf "$work/site/mujoco/experimental" "$work/site/mujoco/mjx/test_data" "$work"/site/mujoco/_render_filament*
tar czf .whl/site.tgz -C "$work/site" .
ls -la .whl/site.tgz

#!/usr/bin/env bash
# Restores the scene-set-1 kitchen policies' weights into results/v1/checkpoints/ from the
# commit that stored them. They stay out of the working tree so that the tree fits a device
# command (64 MiB); this needs a clone with full history (not --depth).
set -eu
COMMIT=159a946b9c20a248b9c2fb1c2d1956c58cc12330
cd "$(git rev-parse --show-toplevel)"
for method in baseline referencing intervention referencing-intervention; do
  path=results/v1/checkpoints/kitchen/$method/checkpoints/params.npz
  mkdir -p "$(dirname "$path")"
  git show "$COMMIT:$path" > "$path.tmp"
  mv "$path.tmp" "$path"
  echo "restored $path"
done

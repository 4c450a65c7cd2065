#!/usr/bin/env bash
# Generates the pictures of README.md and lenses/README.md into docs/images/ with polyopt plot:
# the layout of every corpus lens (layout_NAME.svg), and the error map of the degree-5 Taylor
# expansion of a few (error_NAME.svg). Run after scripts/build.sh:  bash scripts/plots.sh
set -euo pipefail
cd "$(dirname "$0")/.."
polyopt=build/polyopt
[ -x "$polyopt" ] || { echo "scripts/plots.sh: build first (bash scripts/build.sh)" >&2; exit 1; }
mkdir -p docs/images
for lens in lenses/*.json; do
  [ "$(basename "$lens")" = regression.json ] && continue  # rays for the regression test, not a lens
  name=$(basename "$lens" .json)
  "$polyopt" plot "$lens" --kind layout -o "docs/images/layout_$name.svg"
done
for name in cooke_triplet double_gauss_50mm anamorphic; do
  "$polyopt" plot "lenses/$name.json" --kind error --degree 5 -o "docs/images/error_$name.svg"
done
# Each picture stays small enough to commit.
for f in docs/images/layout_*.svg docs/images/error_*.svg; do
  size=$(stat -c %s "$f")
  [ "$size" -le 61440 ] || { echo "scripts/plots.sh: $f is $size bytes, more than 60 KiB" >&2; exit 1; }
done
echo "scripts/plots.sh: wrote $(ls docs/images/*.svg | wc -l) pictures into docs/images/"

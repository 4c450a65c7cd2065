#!/usr/bin/env bash
# The README's "Lens flare" pictures: the flare scene (two distant suns, one in the field and one
# just outside it, every two-reflection ghost added) rendered through the polynomials (the lens
# and each ghost, CPU) and through the exact tracer (--exact: the exact aiming for the image,
# each ghost's reflection sequence traced exactly), with the same seed, and the PSNR between them.
# Writes docs/images/flare_<lens>_{poly,exact}.png and prints the README table.
# Usage: scripts/flare_gallery.sh [WIDTH] [SPP]   (defaults 240 and 4; about a minute on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
polyopt=build/polyopt
width=${1:-240}
spp=${2:-4}
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
# name | lens | compile options (the ghosts are compiled with them too) | PNG exposure (stops)
cases=(
  "double_gauss|lenses/double_gauss_50mm.json|--degree 7|2"
  "cooke_triplet|lenses/cooke_triplet.json|--degree 7|2"
)
echo "| lens | options | polynomials | exact | PSNR |"
echo "|---|---|---|---|---|"
for c in "${cases[@]}"; do
  IFS='|' read -r name lens compile exposure <<<"$c"
  # shellcheck disable=SC2086
  $polyopt render "$lens" $compile --scene flare --cpu --width "$width" --spp "$spp" --exposure "$exposure" \
    -o "$out/flare_${name}_poly.png" --raw "$tmp/poly.pfm" 2>/dev/null
  # shellcheck disable=SC2086
  $polyopt render "$lens" $compile --scene flare --exact --width "$width" --spp "$spp" --exposure "$exposure" \
    -o "$out/flare_${name}_exact.png" --raw "$tmp/exact.pfm" 2>/dev/null
  psnr=$($polyopt render --compare "$tmp/exact.pfm" "$tmp/poly.pfm" | sed -E 's/.*psnr ([^ ]+) dB.*/\1/')
  echo "| $(basename "$lens") | $compile, --exposure $exposure | ![](docs/images/flare_${name}_poly.png) | ![](docs/images/flare_${name}_exact.png) | $psnr dB |"
done

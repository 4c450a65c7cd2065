#!/usr/bin/env bash
# The README's "Rendering" gallery: corpus lenses rendered through the polynomials (the render
# kernel on the default OpenCL device, float) and through the exact aiming (CPU) with the same
# seed, the chart and the bokeh scene, and the PSNR between them; then the example scene file
# (docs/scenes/example.json) through the double Gauss.
# Writes docs/images/render_<case>_<scene>_{poly,exact}.png and prints the README table.
# Usage: scripts/render_gallery.sh [WIDTH] [SPP]   (defaults 200 and 8; about 2 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
polyopt=build/polyopt
width=${1:-200}
spp=${2:-8}
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
# case name | lens | compile options | render options
cases=(
  "double_gauss_open|lenses/double_gauss_50mm.json|--degree 11|"
  "double_gauss_f4|lenses/double_gauss_50mm.json|--degree 11|--fstop 4"
  "wide_angle|lenses/wide_angle_28mm.json|--fit --degree 9|"
  "anamorphic_cine|lenses/anamorphic_cine.json|--fit --degree 9|"
)
echo "| lens | options | scene | polynomials | exact | PSNR |"
echo "|---|---|---|---|---|---|"
for c in "${cases[@]}"; do
  IFS='|' read -r name lens compile render <<<"$c"
  scenes="chart bokeh"
  [ "$name" = double_gauss_open ] && scenes="chart bokeh docs/scenes/example.json"
  for scene in $scenes; do
    base="render_${name}_$(basename "$scene" .json)"
    # shellcheck disable=SC2086
    $polyopt render "$lens" $compile $render --scene "$scene" --width "$width" --spp "$spp" \
      -o "$out/${base}_poly.png" --raw "$tmp/poly.pfm" 2>/dev/null
    # shellcheck disable=SC2086
    $polyopt render "$lens" $compile $render --scene "$scene" --width "$width" --spp "$spp" --exact \
      -o "$out/${base}_exact.png" --raw "$tmp/exact.pfm" 2>/dev/null
    psnr=$($polyopt render --compare "$tmp/exact.pfm" "$tmp/poly.pfm" | sed -E 's/.*psnr ([^ ]+) dB.*/\1/')
    echo "| $(basename "$lens") | $compile $render | $scene | ![](docs/images/${base}_poly.png) | ![](docs/images/${base}_exact.png) | $psnr dB |"
  done
done

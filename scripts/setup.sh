#!/usr/bin/env bash
# Installs what polyopt needs to build and test on Debian 12, only when something is missing.
# The OpenCL C++ bindings (opencl-clhpp-headers) for the device layer; Eigen for the fits' least
# squares, libpng for render's PNG output; clang for the strict C99 checks of the C target;
# librsvg2-bin and chromium for the plot tests (SVG rendering, the HTML report in headless
# Chromium). Extra Debian packages given as arguments are installed the same way
# (scripts/fuzz.sh adds clang).
set -euo pipefail
packages=(cmake g++ make pkg-config libcli11-dev nlohmann-json3-dev libfmt-dev catch2
          ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers pocl-opencl-icd libeigen3-dev clang libpng-dev
          librsvg2-bin chromium "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "polyopt: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

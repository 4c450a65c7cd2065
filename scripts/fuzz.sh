#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/, ASan + UBSan) in build-fuzz with clang and runs each
# for FUZZ_SECONDS (default 60). Fails on any crash, leak, timeout, out-of-memory or sanitizer
# report; the input that caused it is copied to tests/fuzz/regressions/<target>/, which the
# regular test suite replays ([fuzz-regression]). Seeds: lenses/*.json, tests/fuzz/seeds/, and
# blobs compiled here by build/polyopt.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${FUZZ_SECONDS:-60}"
targets=(fuzz_prescription fuzz_rays_csv fuzz_blob fuzz_compile fuzz_import)

# clang and its runtime (libFuzzer, the sanitizers), only when missing.
bash scripts/setup.sh clang libclang-rt-14-dev

# The regular build makes the blob seeds; the fuzz build is its own directory.
bash scripts/build.sh
if [ ! -f build-fuzz/CMakeCache.txt ]; then
  mkdir -p build-fuzz
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOLYOPT_FUZZ=ON \
    -DPOLYOPT_BUILD_TESTS=OFF -DPOLYOPT_BUILD_CLI=OFF > build-fuzz/configure.log 2>&1 ||
    { cat build-fuzz/configure.log; exit 1; }
fi
cmake --build build-fuzz -j "$(nproc)" --target "${targets[@]}" > build-fuzz/build.log 2>&1 ||
  { cat build-fuzz/build.log; exit 1; }

# Seed corpora, rebuilt each run; what the fuzzers add goes to build-fuzz/corpus/<target>.
seeds=build-fuzz/seeds
rm -rf "$seeds"
mkdir -p "$seeds"/fuzz_prescription "$seeds"/fuzz_rays_csv "$seeds"/fuzz_blob "$seeds"/fuzz_compile "$seeds"/fuzz_import
cp tests/fuzz/seeds/import/* "$seeds"/fuzz_import/
cp lenses/*.json "$seeds"/fuzz_prescription/
cp lenses/*.json "$seeds"/fuzz_compile/
cp tests/fuzz/seeds/rays/*.csv "$seeds"/fuzz_rays_csv/
cp tests/fuzz/seeds/blob/*.poly "$seeds"/fuzz_blob/
for spec in "singlet.json --degree 1" "singlet.json --degree 3 --lambert" "cooke_triplet.json --degree 2" \
            "achromat.json --degree 2 --spectral" "double_gauss_50mm.json --degree 1 --reverse"; do
  read -r lens flags <<< "$spec"
  out="$seeds/compile/${lens%.json}${flags// /}"
  mkdir -p "$out"
  # shellcheck disable=SC2086
  build/polyopt compile "lenses/$lens" $flags -o "$out" > /dev/null
  cp "$out"/*.poly "$seeds/fuzz_blob/${lens%.json}${flags// /}.poly"
done

status=0
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t
  artifacts=build-fuzz/artifacts/$t
  rm -rf "$artifacts"
  mkdir -p "$corpus" "$artifacts"
  log=build-fuzz/$t.log
  # detect_leaks is on by default with ASan; a leak fails the run like a crash.
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     "build-fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
     -artifact_prefix="$artifacts/" "$corpus" "$seeds/$t" > "$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
    echo "polyopt: $t: $runs executions in ${seconds} s, no failure"
  else
    status=1
    echo "polyopt: $t FAILED; log: $log"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$log" | head -20 || true
    mkdir -p "tests/fuzz/regressions/$t"
    for f in "$artifacts"/*; do
      [ -f "$f" ] || continue
      cp "$f" "tests/fuzz/regressions/$t/"
      echo "polyopt: kept $f as tests/fuzz/regressions/$t/$(basename "$f")"
    done
  fi
done
exit $status

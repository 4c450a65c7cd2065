#!/usr/bin/env bash
# Builds the library, the binary and the whole test suite with AddressSanitizer and
# UndefinedBehaviorSanitizer in build-asan (asserts on, every report fatal) and runs ctest there.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
flags="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all"
if [ ! -f build-asan/CMakeCache.txt ]; then
  mkdir -p build-asan
  # -O1 -g without NDEBUG: fast enough for the corpus, with the internal assertions checked.
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="$flags" > build-asan/configure.log 2>&1 || { cat build-asan/configure.log; exit 1; }
fi
cmake --build build-asan -j "$(nproc)" > build-asan/build.log 2>&1 || { cat build-asan/build.log; exit 1; }
# PoCL and the LLVM inside it (which compiles our kernels) leave allocations behind at exit (2
# direct leaks of 16 bytes in libpocl, the rest LLVM objects they own). They are not ours: leaks
# with a PoCL or LLVM frame are suppressed; every other leak, in polyopt or the tests, still fails.
printf 'leak:libpocl.so\nleak:libLLVM\n' > build-asan/lsan.supp
export LSAN_OPTIONS="suppressions=$PWD/build-asan/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:check_initialization_order=1
# The fitted corpus (corpus_fit) runs the same code as the unit tests' fits on every lens at its
# configured degree, minutes of Eigen at -O1 with its assertions on: the Release run covers it.
# The CUDA check (cuda_check) runs no polyopt code beyond what the unit tests do, and the CUDA
# runtime is not ASan-clean (it wants protect_shadow_gap=0): it runs in the Release suite only.
cd build-asan
ctest --output-on-failure -E "corpus_fit|cuda_check|^pocl$"
# The PoCL group runs with leak checking off. At exit LeakSanitizer stops every thread to scan
# memory, and its tracer intermittently crashes on PoCL's worker threads ("Tracer caught signal
# 11", "LeakSanitizer has encountered a fatal error") after every test has passed: a sanitizer
# failure, not a leak. ASan and UBSan still check every access there, and the OpenCL host code's
# leaks are still checked by the cli group, whose polyopt processes compile, validate and render
# through PoCL with leak checking on.
ASAN_OPTIONS="${ASAN_OPTIONS/detect_leaks=1/detect_leaks=0}" ctest --output-on-failure -R "^pocl$"

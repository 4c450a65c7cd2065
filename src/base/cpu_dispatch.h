// Compiling a hot loop for the machine it runs on. Debian builds for baseline x86-64 (SSE2, two
// doubles a vector); POLYOPT_CPU_CLONES compiles a function three times, for baseline, AVX2 + FMA
// and AVX-512 (the x86-64-v3 and -v4 levels), and the loader picks by the CPU's features, so the
// loop uses the widest units the machine has. POLYOPT_ALWAYS_INLINE makes a helper (or a lambda)
// part of each clone, compiled for the clone's target, instead of a baseline call.
#pragma once

#if defined(__GNUC__)
#define POLYOPT_ALWAYS_INLINE __attribute__((always_inline))
#else
#define POLYOPT_ALWAYS_INLINE
#endif

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define POLYOPT_CPU_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define POLYOPT_CPU_CLONES
#endif

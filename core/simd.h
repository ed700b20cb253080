// WMFC_SIMD_CLONES: a function compiled for AVX-512, AVX2 and the baseline, of which the dynamic
// loader picks the best the CPU has (GCC's target_clones, through an ifunc resolver).
//
// Under ThreadSanitizer (scripts/test.sh --tsan) the resolver is instrumented too, and it runs
// while the program is loaded, before the sanitizer's runtime exists: the program would crash
// before main. There, the baseline version alone.
#pragma once

#if defined(__SANITIZE_THREAD__)
#define WMFC_SIMD_CLONES
#else
#define WMFC_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#endif

// AMPPI_TARGET_CLONES: function multiversioning for the few hot loops that gain from AVX2 in a
// portable build (the normal streams, the solver's lane-parallel rollouts, the batched
// free-flight step).
//
// In a baseline x86-64 build, GCC compiles a function marked with it twice, for AVX2 and for the
// baseline, and the loader picks the one the CPU runs (an ifunc: GCC on x86-64 Linux only;
// elsewhere, and where the build already targets AVX2, the macro is empty). AVX2 without FMA:
// the clone rounds every operation as the baseline does, so both give the same bits. Define
// AMPPI_TARGET_CLONES (empty) before including amppi to turn it off.
#pragma once

#if !defined(AMPPI_TARGET_CLONES)
// Not under ThreadSanitizer, whose runtime is not up yet when the loader runs ifunc resolvers.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && \
    !defined(__AVX2__) && !defined(__SANITIZE_THREAD__)
#define AMPPI_TARGET_CLONES __attribute__((target_clones("avx2", "default")))
// The AVX2 clones are what runs on any CPU of the last decade: Lanes sizes its chunks for them.
#define AMPPI_AVX2_CLONES 1
#else
#define AMPPI_TARGET_CLONES
#endif
#endif
#if !defined(AMPPI_AVX2_CLONES)
#define AMPPI_AVX2_CLONES 0
#endif

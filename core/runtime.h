// Process-wide runtime settings: thread counts and seeding, plus facts for `wmfc info`.
#pragma once

#include <cstdint>
#include <string>

namespace wmfc {

// Sets LibTorch's intra-op threads, OpenCV's threads and, when the loaded BLAS is OpenBLAS and
// OPENBLAS_NUM_THREADS is not set, OpenBLAS's own threads, which LibTorch does not set: left
// at the core count, they spin beside a one-thread run (docs/runtime.md, "Where the tail came
// from"). 0 = all cores (LibTorch here defaults to one thread, so this must be called at start-up).
void set_threads(int threads);
int threads_in_use();
// OpenBLAS's own threads (a process-wide pool): set to `threads` unless OPENBLAS_NUM_THREADS is
// set; a no-op under another BLAS. blas_threads() reads it, 0 when the BLAS is not OpenBLAS.
void set_blas_threads(int threads);
int blas_threads();

// Keeps freed tensor memory in the process instead of returning it to the kernel after every
// operation: glibc otherwise maps and unmaps each large activation buffer (tens of MB at the
// tokenizer's sizes) per call, and the page faults cost about a quarter of the run time. Called
// once at start-up; the environment's MALLOC_* settings, when given, take precedence.
void tune_allocator();

// Seeds torch, OpenCV and the returned std engine seed source from one number.
void seed_everything(std::uint64_t seed);

// Which BLAS library the process actually loaded ("OpenBLAS (pthread):
// /usr/lib/.../libopenblas.so.0" or "reference BLAS: ..."); `is_reference` is set when it is the
// slow netlib one.
std::string loaded_blas(bool* is_reference);

// Whether the CPU computes bfloat16 natively (the amx_bf16 or avx512_bf16 flag of
// /proc/cpuinfo), which makes bfloat16 convolutions several times faster than float32 ones;
// elsewhere they are emulated and no faster. The flag that decided, or "" when neither is set.
std::string native_bfloat16_flag();

std::string torch_version();
std::string opencv_version();
std::string opencv_video_backends();

}  // namespace wmfc

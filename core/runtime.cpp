#include "core/runtime.h"

#include <torch/torch.h>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/videoio/registry.hpp>

#include <dlfcn.h>
#include <malloc.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

namespace wmfc {

void set_threads(int threads) {
  const int n =
      threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  torch::set_num_threads(n);
  cv::setNumThreads(n);
  set_blas_threads(n);
}

void set_blas_threads(int threads) {
  if (std::getenv("OPENBLAS_NUM_THREADS")) return;
  // OpenBLAS is reached through LibTorch's BLAS, not linked here: look its setter up by name, so
  // another BLAS (which has no such threads) just lacks the symbol.
  using SetBlasThreads = void (*)(int);
  if (auto* set = reinterpret_cast<SetBlasThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    set(std::max(1, threads));
}

int blas_threads() {
  using GetBlasThreads = int (*)();
  auto* get = reinterpret_cast<GetBlasThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  return get ? get() : 0;
}

void tune_allocator() {
  // Largest mmap threshold glibc accepts on 64-bit (32 MiB): buffers below it come from the heap.
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, 32 << 20);
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, 1 << 30);
  if (!std::getenv("MALLOC_TOP_PAD_")) mallopt(M_TOP_PAD, 64 << 20);
}

int threads_in_use() {
  return torch::get_num_threads();
}

void seed_everything(std::uint64_t seed) {
  torch::manual_seed(seed);
  cv::theRNG().state = seed == 0 ? 0x1234abcdULL : seed;
}

std::string loaded_blas(bool* is_reference) {
  // Make sure LibTorch has pulled in its BLAS, then read which file the loader mapped.
  auto a = torch::ones({64, 64});
  (void)torch::mm(a, a);
  std::ifstream maps("/proc/self/maps");
  std::string line;
  std::string found;
  while (std::getline(maps, line)) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string file = line.substr(slash);
    if (file.find("openblas") != std::string::npos || file.find("libblas") != std::string::npos ||
        file.find("blis") != std::string::npos || file.find("mkl") != std::string::npos) {
      found = file;
      if (file.find("openblas") != std::string::npos) break;
    }
  }
  bool reference = found.empty() || (found.find("openblas") == std::string::npos &&
                                     found.find("blis") == std::string::npos &&
                                     found.find("mkl") == std::string::npos);
  if (is_reference) *is_reference = reference;
  if (found.empty()) return "unknown (no BLAS library mapped)";
  std::string name = "reference BLAS (netlib)";
  if (found.find("openblas") != std::string::npos) {
    name = found.find("pthread") != std::string::npos  ? "OpenBLAS (pthread)"
           : found.find("openmp") != std::string::npos ? "OpenBLAS (openmp)"
                                                       : "OpenBLAS";
  } else if (found.find("blis") != std::string::npos) {
    name = "BLIS";
  } else if (found.find("mkl") != std::string::npos) {
    name = "MKL";
  }
  return name + ": " + found;
}

std::string native_bfloat16_flag() {
  static const std::string flag = [] {
    std::ifstream cpuinfo("/proc/cpuinfo");
    for (std::string line; std::getline(cpuinfo, line);) {
      if (line.rfind("flags", 0) != 0) continue;
      const std::string padded = line + " ";
      for (const char* f : {"amx_bf16", "avx512_bf16"}) {
        if (padded.find(std::string(" ") + f + " ") != std::string::npos) return std::string(f);
      }
      return std::string();
    }
    return std::string();
  }();
  return flag;
}

std::string torch_version() {
  return TORCH_VERSION;
}
std::string opencv_version() {
  return CV_VERSION;
}

std::string opencv_video_backends() {
  std::string out;
  for (auto api : cv::videoio_registry::getStreamBackends()) {
    out += (out.empty() ? "" : ", ") + cv::videoio_registry::getBackendName(api);
  }
  return out.empty() ? "none" : out;
}

}  // namespace wmfc

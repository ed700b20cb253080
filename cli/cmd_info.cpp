// `wmfc info`: library versions, threads, the BLAS actually loaded and OpenCV's video back ends.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli/commands.h"
#include "core/runtime.h"

namespace wmfc::cli {

void add_info_command(CLI::App& app, Registry& registry) {
  registry.add(app, "info", "print library versions, threads in use and the BLAS loaded", [] {
    bool reference = false;
    const std::string blas = loaded_blas(&reference);
    std::printf("wmfc        %s\n", WMFC_VERSION);
    std::printf("libtorch    %s (CPU%s)\n", torch_version().c_str(), "");
    std::printf("opencv      %s\n", opencv_version().c_str());
    std::printf("threads     %d\n", threads_in_use());
    std::printf("blas        %s\n", blas.c_str());
    if (const int n = blas_threads(); n > 0) std::printf("blas threads %d\n", n);
    const std::string flag = native_bfloat16_flag();
    const std::string bfloat16 =
        flag.empty() ? "emulated (calibration.tokenizer_precision auto = float32)"
                     : "native, " + flag + " (calibration.tokenizer_precision auto = bfloat16)";
    std::printf("bfloat16    %s\n", bfloat16.c_str());
    std::printf("video io    %s\n", opencv_video_backends().c_str());
    if (reference) {
      spdlog::warn(
          "LibTorch is using the reference BLAS, about 30x slower than OpenBLAS: "
          "install libopenblas0-pthread (scripts/install_deps.sh does)");
    }
  });
}

}  // namespace wmfc::cli

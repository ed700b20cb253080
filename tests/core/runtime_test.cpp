#include "core/runtime.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdlib>
#include <string>

namespace {

// install_deps.sh installs OpenBLAS (pthread): LibTorch's BLAS has threads of its own, which
// --threads must set as well.
TEST(Runtime, SetThreadsAlsoSetsOpenBlasThreadsUnlessTheEnvironmentDoes) {
  bool reference = true;
  const std::string blas = wmfc::loaded_blas(&reference);
  ASSERT_NE(blas.find("OpenBLAS"), std::string::npos) << blas;
  ::unsetenv("OPENBLAS_NUM_THREADS");
  wmfc::set_threads(1);
  EXPECT_EQ(torch::get_num_threads(), 1);
  EXPECT_EQ(wmfc::blas_threads(), 1);
  wmfc::set_threads(2);
  EXPECT_EQ(wmfc::blas_threads(), 2);

  ::setenv("OPENBLAS_NUM_THREADS", "2", 1);  // the user's setting wins
  wmfc::set_threads(1);
  EXPECT_EQ(torch::get_num_threads(), 1);
  EXPECT_EQ(wmfc::blas_threads(), 2);
  ::unsetenv("OPENBLAS_NUM_THREADS");
}

}  // namespace

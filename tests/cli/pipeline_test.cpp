// End to end at micro scale: synth → tokenizer train → encode → train (with --resume), through
// the `wmfc` binary exactly as a user runs it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/cli/run_wmfc.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::run_wmfc;
using wmfc::test::TempDir;

namespace {

std::string read(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_lines(const fs::path& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);)
    ++n;
  return n;
}

}  // namespace

TEST(Pipeline, MicroScaleSynthTokenizerEncodeTrainResume) {
  TempDir dir;
  const std::string experiments = std::string(WMFC_SOURCE_DIR) + "/experiments";
  const fs::path data = dir.path / "data";
  auto r = run_wmfc("--quiet synth --config " + experiments + "/synth.yaml --scale micro --out " +
                    data.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(data / "manifest.yaml"));
  r = run_wmfc("manifest check " + (data / "manifest.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;

  // A small tokenizer keeps the test in seconds; the defaults are exercised by reproduce.sh.
  const std::string sets =
      " --set data.manifest=" + (data / "manifest.yaml").string() +
      " --set cache.dir=" + (dir.path / "cache").string() +
      " --set tokenizer.checkpoint=" + (dir.path / "tok/tokenizer.pt").string() +
      " --set tokenizer.native.widths=[16,24,32] --set data.trim_frames=0" +
      " --set data.resolution=[128,64]";
  r = run_wmfc("--quiet tokenizer train -c " + experiments + "/tokenizer.yaml" + sets +
               " --set train.epochs=1 --set train.out=" + (dir.path / "tok").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir.path / "tok/tokenizer.pt"));
  EXPECT_NE(r.output.find("PSNR"), std::string::npos) << r.output;

  r = run_wmfc("--quiet encode -c " + experiments + "/common.yaml" + sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 hits"), std::string::npos) << r.output;
  r = run_wmfc("--quiet encode -c " + experiments + "/common.yaml" + sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 misses, 0 rebuilt"), std::string::npos) << r.output;

  const std::string out = (dir.path / "success").string();
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.epochs=1 --set train.out=" + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"best.pt", "last.pt", "metrics.csv", "metrics.jsonl",
                           "config.resolved.yaml", "train.log"}) {
    EXPECT_TRUE(fs::exists(dir.path / "success" / name)) << name;
  }
  EXPECT_EQ(count_lines(dir.path / "success/metrics.csv"), 2);

  // A second run into the same folder is refused; --resume with more epochs continues it.
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.out=" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("already holds a run"), std::string::npos) << r.output;
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.epochs=2 --resume --set train.out=" + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(count_lines(dir.path / "success/metrics.csv"), 3);
  // --resume with another config is refused, naming the key.
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.lr=0.5 --resume --set train.out=" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("train.lr: 0.001 → 0.5"), std::string::npos) << r.output;

  // The failure model trains from its own config.
  r = run_wmfc("--quiet train -c " + experiments + "/failure.yaml" + sets +
               " --set train.epochs=1 --set train.out=" + (dir.path / "failure").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(read(dir.path / "failure/config.resolved.yaml").find("class: failure"),
            std::string::npos);
}

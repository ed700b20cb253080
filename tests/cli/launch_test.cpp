// `wmfc launch`: data-parallel training as separate processes on loopback, against one process
// with the whole batch, and a job whose rank is killed.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tests/cli/run_wmfc.h"
#include "tests/cli/spawn.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::run_wmfc;
using wmfc::test::TempDir;

namespace {

// The micro data set, a small tokenizer and its latents, made once for the suite.
class Launch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("wmfc-launch");
    const fs::path data = dir_->path / "data";
    auto r = run_wmfc("--quiet synth --config " + experiments() +
                      "/synth.yaml --scale micro --out " + data.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    sets_ = " --set data.manifest=" + (data / "manifest.yaml").string() +
            " --set cache.dir=" + (dir_->path / "cache").string() +
            " --set tokenizer.checkpoint=" + (dir_->path / "tok/tokenizer.pt").string() +
            " --set tokenizer.native.widths=[16,24,32] --set data.trim_frames=0" +
            " --set data.resolution=[128,64]";
    r = run_wmfc("--quiet tokenizer train -c " + experiments() + "/tokenizer.yaml" + sets_ +
                 " --set train.epochs=1 --set train.out=" + (dir_->path / "tok").string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = run_wmfc("--quiet encode -c " + experiments() + "/common.yaml" + sets_);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string experiments() { return std::string(WMFC_SOURCE_DIR) + "/experiments"; }

  static TempDir* dir_;
  static std::string sets_;
};

TempDir* Launch::dir_ = nullptr;
std::string Launch::sets_;

// metrics.csv as column → values, without the wall-clock columns.
std::map<std::string, std::vector<double>> metrics(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream names(line);
  for (std::string name; std::getline(names, name, ',');)
    header.push_back(name);
  std::map<std::string, std::vector<double>> columns;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string field;
    for (std::size_t i = 0; std::getline(fields, field, ','); ++i) {
      if (header[i] != "epoch_time_s" && header[i] != "pairs_per_s")
        columns[header[i]].push_back(std::stod(field));
    }
  }
  return columns;
}

void expect_close(const std::map<std::string, std::vector<double>>& got,
                  const std::map<std::string, std::vector<double>>& want, double relative) {
  ASSERT_EQ(got.size(), want.size());
  for (const auto& [column, values] : want) {
    ASSERT_EQ(got.at(column).size(), values.size()) << column;
    for (std::size_t e = 0; e < values.size(); ++e) {
      EXPECT_NEAR(got.at(column)[e], values[e], relative * std::abs(values[e]) + 1e-9)
          << column << " epoch " << e + 1;
    }
  }
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
    ++n;
  return n;
}

}  // namespace

// The world model: 2 processes × batch 16 against 1 × batch 32 (float32 sums in another order,
// hence a tolerance); only rank 0 reports and writes.
TEST_F(Launch, TwoRanksTrainTheWorldModelAsOneProcessWithTheWholeBatch) {
  const std::string train =
      " train -c " + experiments() + "/success.yaml" + sets_ + " --set train.epochs=3";
  auto one =
      run_wmfc("--quiet --threads 1" + train +
               " --set train.batch_size=32 --set train.out=" + (dir_->path / "one").string());
  ASSERT_EQ(one.exit_code, 0) << one.output;
  auto two =
      run_wmfc("--quiet launch --nproc 2 -- --quiet --threads 1" + train +
               " --set train.batch_size=16 --set train.out=" + (dir_->path / "two").string());
  ASSERT_EQ(two.exit_code, 0) << two.output;
  EXPECT_EQ(count_of(two.output, "trained success world model: 3 epochs"), 1u) << two.output;
  expect_close(metrics(dir_->path / "two/metrics.csv"), metrics(dir_->path / "one/metrics.csv"),
               1e-5);
  EXPECT_TRUE(fs::exists(dir_->path / "two/best.pt"));
  EXPECT_TRUE(fs::exists(dir_->path / "two/predictors.json"));
}

TEST_F(Launch, TwoRanksTrainTheTokenizerAsOneProcessWithTheWholeBatch) {
  const std::string train =
      " tokenizer train -c " + experiments() + "/tokenizer.yaml" + sets_ + " --set train.epochs=2";
  auto one =
      run_wmfc("--quiet --threads 1" + train +
               " --set train.batch_size=8 --set train.out=" + (dir_->path / "tok_one").string() +
               " --set tokenizer.checkpoint=" + (dir_->path / "tok_one/tokenizer.pt").string());
  ASSERT_EQ(one.exit_code, 0) << one.output;
  auto two =
      run_wmfc("--quiet launch --nproc 2 -- --quiet --threads 1" + train +
               " --set train.batch_size=4 --set train.out=" + (dir_->path / "tok_two").string() +
               " --set tokenizer.checkpoint=" + (dir_->path / "tok_two/tokenizer.pt").string());
  ASSERT_EQ(two.exit_code, 0) << two.output;
  EXPECT_EQ(count_of(two.output, "trained native tokenizer: 2 epochs"), 1u) << two.output;
  // PSNR is logged per batch, 10·log10(1 / the batch's MSE): a mean over part batches is not the
  // whole batch's, so it is compared loosely; the loss terms are means over the samples.
  auto got = metrics(dir_->path / "tok_two/metrics.csv");
  auto want = metrics(dir_->path / "tok_one/metrics.csv");
  for (const char* column : {"train_psnr_db", "val_psnr_db"}) {
    for (std::size_t e = 0; e < want.at(column).size(); ++e)
      EXPECT_NEAR(got.at(column)[e], want.at(column)[e], 0.5) << column;
    got.erase(column);
    want.erase(column);
  }
  expect_close(got, want, 1e-4);
  EXPECT_TRUE(fs::exists(dir_->path / "tok_two/tokenizer.pt"));
}

// SIGKILL to one rank mid-training: the job ends, with an error, long before the collectives'
// timeout would end it, and the launcher names the rank.
TEST_F(Launch, AKilledRankEndsTheJob) {
  const fs::path out = dir_->path / "killed";
  const std::vector<std::string> arguments = {"launch",
                                              "--nproc",
                                              "2",
                                              "--",
                                              "--threads",
                                              "1",
                                              "train",
                                              "-c",
                                              experiments() + "/success.yaml",
                                              "--set",
                                              "train.epochs=100000",
                                              "--set",
                                              "train.early_stopping.patience=100000",
                                              "--set",
                                              "train.out=" + out.string()};
  std::vector<std::string> all = arguments;
  std::istringstream words(sets_);
  std::vector<std::string> set_words;
  for (std::string w; words >> w;)
    set_words.push_back(w);
  all.insert(all.end(), set_words.begin(), set_words.end());
  ::setenv("WMFC_DIST_TIMEOUT", "60", 1);
  const auto job =
      wmfc::test::spawn_wmfc(all, -1, dir_->path / "killed.out", dir_->path / "killed.err");
  ::unsetenv("WMFC_DIST_TIMEOUT");
  ASSERT_TRUE(wmfc::test::wait_until([&] { return fs::exists(out / "last.pt"); }, 60));
  // The launcher's children are the ranks, in rank order.
  std::ifstream children("/proc/" + std::to_string(job.pid) + "/task/" + std::to_string(job.pid) +
                         "/children");
  pid_t rank0 = 0, rank1 = 0;
  children >> rank0 >> rank1;
  ASSERT_GT(rank1, 0);
  const auto killed = std::chrono::steady_clock::now();
  ::kill(rank1, SIGKILL);
  const int code = wmfc::test::wait_exit(job, 50);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  std::ifstream err_file(dir_->path / "killed.err");
  const std::string err((std::istreambuf_iterator<char>(err_file)), {});
  EXPECT_NE(code, 0) << err;
  EXPECT_NE(code, -1) << "the job did not end within 50 s: " << err;
  EXPECT_LT(seconds, 30.0);
  EXPECT_NE(err.find("launch: rank 1 (pid " + std::to_string(rank1) +
                     ") was killed by signal Killed; stopping the other ranks"),
            std::string::npos)
      << err;
}

// encode, calibrate and eval with 2 ranks write byte for byte what one process writes.
TEST_F(Launch, ShardedEncodeCalibrateAndEvalWriteWhatOneProcessWrites) {
  const fs::path d = dir_->path / "sharded";
  for (const char* model : {"success", "failure"}) {
    auto r = run_wmfc("--quiet --threads 1 train -c " + experiments() + "/" + model + ".yaml" +
                      sets_ + " --set train.epochs=1 --set train.out=" + (d / model).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const std::string one = "--quiet --threads 1 ";
  const std::string two = "--quiet launch --nproc 2 -- --quiet --threads 1 ";
  const std::string encode = "encode -c " + experiments() + "/common.yaml" + sets_;
  auto r = run_wmfc(one + encode + " --set cache.dir=" + (d / "cache1").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = run_wmfc(two + encode + " --set cache.dir=" + (d / "cache2").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("videos 9: 0 hits, 9 misses"), std::string::npos) << r.output;
  int diff = -1;
  wmfc::test::shell_output("diff -r " + (d / "cache1").string() + " " + (d / "cache2").string(),
                           &diff);
  EXPECT_EQ(diff, 0) << "latent caches differ";

  const std::string runs = sets_ + " --set calibration.success_run=" + (d / "success").string() +
                           " --set calibration.failure_run=" + (d / "failure").string();
  const std::string calibrate = "calibrate -c " + experiments() + "/paper.yaml" + runs;
  r = run_wmfc(one + calibrate + " --set calibration.bands=" + (d / "b1/bands.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = run_wmfc(two + calibrate + " --set calibration.bands=" + (d / "b2/bands.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  wmfc::test::shell_output("diff -r " + (d / "b1").string() + " " + (d / "b2").string(), &diff);
  EXPECT_EQ(diff, 0) << "bands differ";

  const std::string eval = "eval -c " + experiments() + "/paper.yaml" + runs +
                           " --set calibration.bands=" + (d / "b1/bands.json").string();
  r = run_wmfc(one + eval + " --set eval.out=" + (d / "e1").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = run_wmfc(two + eval + " --set eval.out=" + (d / "e2").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Everything but the lines that name the output folder.
  wmfc::test::shell_output(
      "diff -r -I '" + d.string() + "/e[12]' " + (d / "e1").string() + " " + (d / "e2").string(),
      &diff);
  EXPECT_EQ(diff, 0) << "eval results differ";
}

TEST_F(Launch, OtherCommandsRefuseToRunAsRanks) {
  auto r = run_wmfc("--quiet launch --nproc 2 -- predictors -c " + experiments() + "/success.yaml" +
                    sets_);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("wmfc: error: WORLD_SIZE=2: only tokenizer train, train, encode, "
                          "calibrate and eval run data-parallel; run this command in one process"),
            std::string::npos)
      << r.output;
  r = run_wmfc("launch --nproc 2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
}

#include "core/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::Config;
using wmfc::ConfigError;

using wmfc::test::error_of;
using wmfc::test::TempDir;

TEST(Config, ReadsTypedValuesAndDefaults) {
  Config c =
      Config::parse("train:\n  epochs: 4\n  optimizer:\n    lr: 0.001\n  name: run\n", "t.yaml");
  auto train = c.root().child("train");
  EXPECT_EQ(train.integer("epochs", 10), 4);
  EXPECT_DOUBLE_EQ(train.child("optimizer").positive("lr", 1e-3), 0.001);
  EXPECT_EQ(train.text("name", "x"), "run");
  EXPECT_EQ(train.integer("batch_size", 32), 32);
  EXPECT_TRUE(train.boolean("shuffle", true));
  EXPECT_NO_THROW(c.root().reject_unknown());
}

TEST(Config, OutOfRangeNamesFileLineAndKeyPath) {
  Config c = Config::parse("train:\n  epochs: 4\n  optimizer:\n    lr: -1\n", "success.yaml");
  EXPECT_EQ(error_of([&] { c.root().child("train").child("optimizer").positive("lr", 1e-3); }),
            "success.yaml:4: train.optimizer.lr: must be > 0, got -1");
}

TEST(Config, UnknownKeyIsAnError) {
  Config c = Config::parse("train:\n  epochs: 4\n  epoch: 5\n", "a.yaml");
  c.root().child("train").integer("epochs", 10);
  EXPECT_EQ(error_of([&] { c.root().reject_unknown(); }), "a.yaml:3: train.epoch: unknown key");
}

TEST(Config, UnknownTopLevelSection) {
  Config c = Config::parse("trian:\n  epochs: 4\n", "a.yaml");
  c.root().child("train").integer("epochs", 10);
  EXPECT_EQ(error_of([&] { c.root().reject_unknown(); }), "a.yaml:1: trian: unknown key");
}

TEST(Config, WrongTypeIsAnError) {
  Config c = Config::parse("train:\n  epochs: many\n  lr: [1, 2]\n  flag: maybe\n", "a.yaml");
  auto train = c.root().child("train");
  EXPECT_EQ(error_of([&] { train.integer("epochs", 10); }),
            "a.yaml:2: train.epochs: must be an integer, got 'many'");
  EXPECT_EQ(error_of([&] { train.number("lr", 1); }),
            "a.yaml:3: train.lr: must be a number, got [1, 2]");
  EXPECT_EQ(error_of([&] { train.boolean("flag", true); }),
            "a.yaml:4: train.flag: must be true or false, got 'maybe'");
  EXPECT_EQ(error_of([&] { c.root().child("train").child("epochs"); }),
            "a.yaml:2: train.epochs: must be a map of keys, got many");
}

TEST(Config, ChoiceListsTheAllowedValues) {
  Config c = Config::parse("loss:\n  cross_mode: wild\n", "a.yaml");
  EXPECT_EQ(error_of([&] {
              c.root().child("loss").choice("cross_mode", "hinge", {"hinge", "paper"});
            }),
            "a.yaml:2: loss.cross_mode: must be one of hinge|paper, got 'wild'");
}

TEST(Config, MalformedYamlNamesFileAndLine) {
  TempDir dir;
  auto file = dir.write("bad.yaml", "train:\n  epochs: [1, 2\n  lr: 3\n");
  const std::string message = error_of([&] { Config::load(file); });
  EXPECT_NE(message.find(file.string() + ":"), std::string::npos) << message;
  EXPECT_NE(message.find("malformed YAML"), std::string::npos) << message;
}

// Found by fuzz_config (fuzz/regressions/fuzz_config): yaml-cpp exceptions other than parse
// errors escaped as untyped exceptions.
TEST(Config, RepeatedKeyIsAnErrorNamingFileAndLine) {
  TempDir dir;
  dir.write("common.yaml", "seed: 0\n");
  auto file = dir.write("a.yaml", "base: common.yaml\ncache:\n  dir: a\ncache:\n  fp16: true\n");
  EXPECT_EQ(error_of([&] { Config::load(file); }),
            file.string() + ":4: cache: the key appears twice in one map");
  EXPECT_EQ(error_of([] { Config::parse("train:\n  lr: 1\n  lr: 2\n", "b.yaml"); }),
            "b.yaml:3: lr: the key appears twice in one map");
}

TEST(Config, BaseThatIsNotAFileIsAnError) {
  TempDir dir;
  auto file = dir.write("a.yaml", "base: /dev/zero\n");
  EXPECT_EQ(error_of([&] { Config::load(file); }), "/dev/zero: config is not a file");
  auto folder = dir.write("b.yaml", "base: .\n");
  EXPECT_EQ(error_of([&] { Config::load(folder); }),
            (dir.path / ".").string() + ": config is not a file");
}

TEST(Config, ListOrMapAsAKeyIsAnError) {
  EXPECT_EQ(error_of([] { Config::parse("train:\n  ? [a, b]\n  : 1\n", "c.yaml"); }),
            "c.yaml:2: a key must be a name, not a list or map");
  Config c = Config::parse("train: {}\n", "d.yaml");
  EXPECT_EQ(error_of([&] { c.set("train={[1]: 2}"); }),
            "--set train={[1]: 2}:1: a key must be a name, not a list or map");
}

TEST(Config, MissingFile) {
  EXPECT_EQ(error_of([] { Config::load("/nonexistent/x.yaml"); }),
            "/nonexistent/x.yaml: config file not found");
}

TEST(Config, BaseInheritanceMergesMapsAndNamesTheRightFile) {
  TempDir dir;
  dir.write("common.yaml", "train:\n  epochs: 10\n  batch_size: 32\n  optimizer:\n    lr: 0.001\n");
  auto child = dir.write("success.yaml",
                         "base: common.yaml\ntrain:\n  epochs: 3\n  optimizer:\n    lr: -2\n");
  Config c = Config::load(child);
  auto train = c.root().child("train");
  EXPECT_EQ(train.integer("epochs", 1), 3);
  EXPECT_EQ(train.integer("batch_size", 1), 32);
  EXPECT_EQ(error_of([&] { train.child("optimizer").positive("lr", 1); }),
            child.string() + ":5: train.optimizer.lr: must be > 0, got -2");
}

TEST(Config, ErrorInBaseFileNamesTheBase) {
  TempDir dir;
  auto base = dir.write("common.yaml", "train:\n  epochs: 10\n  batch_size: 0\n");
  auto child = dir.write("success.yaml", "base: common.yaml\ntrain:\n  epochs: 3\n");
  Config c = Config::load(child);
  EXPECT_EQ(error_of([&] { c.root().child("train").positive_int("batch_size", 32); }),
            base.string() + ":3: train.batch_size: must be >= 1, got 0");
}

TEST(Config, SetOverridesAndCreatesKeys) {
  Config c = Config::parse("train:\n  epochs: 4\n", "a.yaml");
  c.set("train.epochs=7");
  c.set("train.optimizer.lr=0.5");
  c.set("data.resolution=[128, 64]");
  EXPECT_EQ(c.root().child("train").integer("epochs", 1), 7);
  EXPECT_DOUBLE_EQ(c.root().child("train").child("optimizer").number("lr", 1), 0.5);
  EXPECT_EQ(c.root().child("data").integers("resolution", {}),
            (std::vector<std::int64_t>{128, 64}));
  c.set("train.epochs=-3");
  EXPECT_EQ(error_of([&] { c.root().child("train").positive_int("epochs", 1); }),
            "--set train.epochs=-3: train.epochs: must be >= 1, got -3");
  EXPECT_THROW(c.set("no_equals_sign"), wmfc::UsageError);
}

TEST(Config, ResolvedYamlHoldsDefaultsAndRoundTrips) {
  Config c = Config::parse("train:\n  epochs: 4\n", "a.yaml");
  auto train = c.root().child("train");
  train.integer("epochs", 10);
  train.number("lr", 0.25);
  train.text("name", "success");
  train.numbers("quantiles", {0.9, 0.95});
  const std::string yaml = c.resolved_yaml();
  Config back = Config::parse(yaml, "resolved.yaml");
  auto t = back.root().child("train");
  EXPECT_EQ(t.integer("epochs", 0), 4);
  EXPECT_DOUBLE_EQ(t.number("lr", 0), 0.25);
  EXPECT_EQ(t.text("name", ""), "success");
  EXPECT_EQ(t.numbers("quantiles", {}), (std::vector<double>{0.9, 0.95}));
  EXPECT_NO_THROW(back.root().reject_unknown());
}

TEST(Config, PathsResolveAgainstTheFileThatSetThem) {
  TempDir dir;
  fs::create_directories(dir.path / "sub");
  dir.write("common.yaml", "data:\n  manifest: ../data/manifest.yaml\n");
  auto child = dir.write("sub/x.yaml", "base: ../common.yaml\n");
  Config c = Config::load(child);
  EXPECT_EQ(c.root().child("data").path("manifest", ""),
            (dir.path / "../data/manifest.yaml").lexically_normal());
  EXPECT_EQ(c.root().child("data").path("out", "runs/x"), fs::path("runs/x"));
}

TEST(Config, ResolvedYamlRelativeToAFolderTravelsWithIt) {
  TempDir dir;
  dir.write("experiments/common.yaml",
            "data:\n  manifest: ../data/manifest.yaml\ntokenizer:\n  checkpoint: /opt/tok.pt\n"
            "eval:\n  name: x\n");
  Config c = Config::load(dir.path / "experiments/common.yaml");
  // A --set path is relative to the working directory.
  c.set("cache.dir=" + (dir.path / "runs/cache").string());
  const wmfc::Section root = c.root();
  root.child("data").path("manifest", "");
  root.child("tokenizer").path("checkpoint", "");
  root.child("cache").path("dir", "");
  root.child("eval").text("name", "");
  const fs::path runs = dir.path / "runs";
  const std::string before = c.resolved_yaml();
  const std::string yaml = c.resolved_yaml_relative_to(runs);
  EXPECT_EQ(c.resolved_yaml(), before);  // a copy is rewritten, not the config
  EXPECT_NE(yaml.find("dir: cache"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("manifest: " + (dir.path / "data/manifest.yaml").string()), std::string::npos)
      << yaml;
  EXPECT_NE(yaml.find("checkpoint: /opt/tok.pt"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("name: x"), std::string::npos) << yaml;

  // Read back against the folder, wherever it now is: the paths inside it follow it, the others
  // stay where they were.
  const fs::path moved = dir.path / "elsewhere/copy";
  Config back = Config::parse(yaml, "recorded", moved);
  EXPECT_EQ(back.root().child("cache").path("dir", ""), moved / "cache");
  EXPECT_EQ(back.root().child("data").path("manifest", ""), dir.path / "data/manifest.yaml");
  EXPECT_EQ(back.root().child("tokenizer").path("checkpoint", ""), fs::path("/opt/tok.pt"));
}

TEST(Config, ListOfMapsIsReadAndChecked) {
  Config c = Config::parse(
      "scenarios:\n  - {name: glare, weight: 1}\n  - {name: blur, wieght: 2}\n", "s.yaml");
  auto items = c.root().children("scenarios");
  ASSERT_EQ(items.size(), 2u);
  for (auto& s : items) {
    s.text("name", "");
    s.number("weight", 1);
  }
  EXPECT_EQ(error_of([&] { c.root().reject_unknown(); }),
            "s.yaml:3: scenarios[1].wieght: unknown key");
}

TEST(Config, DifferencesListChangedKeys) {
  const auto diff = Config::differences(
      "train: {lr: 0.1, epochs: 2}\ndata: {skip: 1}\n",
      "train: {lr: 0.2, epochs: 4}\nloss: {w: 1}\ndata: {skip: 1}\n", {"train.epochs"});
  EXPECT_EQ(diff, (std::vector<std::string>{"loss.w: (absent) → 1", "train.lr: 0.1 → 0.2"}));
}

TEST(Config, ResolvedYamlOfSectionsLeavesOutPathsAndIgnoredKeys) {
  Config c = Config::parse(
      "data:\n  manifest: m.yaml\n  skip: 2\nloss:\n  w: 1\ntrain:\n  epochs: 3\n", "t.yaml", "/r");
  const auto data = c.root().child("data");
  data.path("manifest", "");
  data.integer("skip", 1);
  data.integer("trim", 100);  // a default: resolved, so it counts
  c.root().child("loss").number("w", 0);
  c.root().child("train").integer("epochs", 1);
  EXPECT_EQ(c.resolved_yaml_of({"loss", "data"}), "loss:\n  w: 1\ndata:\n  skip: 2\n  trim: 100\n");
  EXPECT_EQ(c.resolved_yaml_of({"data", "eval"}, {"data.trim"}), "data:\n  skip: 2\n");
  // Reading did not add the sections it looked up.
  EXPECT_EQ(c.resolved_yaml_of({"eval"}), "{}\n");
}

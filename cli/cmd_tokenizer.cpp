// `wmfc tokenizer train|eval --config experiments/tokenizer.yaml`: trains the native tokenizer on
// unlabelled frames (train split for training, val split for validation, all classes) and
// exports the frozen checkpoint tokenizer.checkpoint (stage::train_tokenizer); `eval` reports its
// reconstruction quality on the test split.
#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/distributed.h"
#include "pipeline/stages.h"

namespace wmfc::cli {
namespace {

void print_quality(const Experiment& e, const TokenizerQuality& t) {
  const ReconstructionQuality& q = t.quality;
  std::printf("tokenizer %s (%s) on %lld held-out test frames at %dx%d: PSNR %.2f dB, SSIM %.4f\n",
              e.tokenizer.checkpoint.string().c_str(), t.tokenizer_hash.c_str(),
              static_cast<long long>(q.frames), e.data.width, e.data.height, q.psnr_db, q.ssim);
}

}  // namespace

void add_tokenizer_command(CLI::App& app, Registry& registry) {
  CLI::App* tokenizer =
      registry.add(app, "tokenizer", "train or assess the native tokenizer", nullptr);
  tokenizer->require_subcommand(1);

  static std::string config_path;
  static std::vector<std::string> overrides;
  static RunFolderFlags run_flags;
  CLI::App* train = registry.add(
      *tokenizer, "train", "train the native tokenizer and export it frozen",
      [] {
        const Experiment e = load_experiment(config_path, overrides);
        const TokenizerRun run = stage::train_tokenizer(e, run_flags.mode(), run_flags.overwrite);
        if (!is_main_process()) return;  // a data-parallel job reports once, from rank 0
        std::printf("trained native tokenizer: %lld epochs, best val_loss %.6g → %s\n",
                    static_cast<long long>(run.fit.epochs), run.fit.best_score,
                    e.tokenizer.checkpoint.string().c_str());
        print_quality(e, run.quality);
      },
      kDataParallel);
  add_experiment_options(train, config_path, overrides);
  add_run_folder_options(train, run_flags);

  static std::string eval_config;
  static std::vector<std::string> eval_overrides;
  CLI::App* eval =
      registry.add(*tokenizer, "eval", "PSNR and SSIM of the tokenizer on the test split", [] {
        const Experiment e = load_experiment(eval_config, eval_overrides);
        print_quality(e, stage::tokenizer_eval(e));
      });
  add_experiment_options(eval, eval_config, eval_overrides);
}

}  // namespace wmfc::cli

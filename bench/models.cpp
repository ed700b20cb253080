#include "bench/models.h"

#include "core/runtime.h"
#include "models/native_tokenizer.h"

namespace wmfc::bench {

ModelsBenchResult bench_models(const ModelsBenchOptions& options) {
  torch::manual_seed(0);
  // Speed does not depend on the weights: an untrained native autoencoder of the configured
  // architecture, frozen exactly as a loaded one is.
  NativeAutoencoder autoencoder(options.tokenizer.native);
  ModelsBenchResult result;
  result.threads = threads_in_use();
  result.tokenizer_parameters = parameter_count(*autoencoder);
  NativeTokenizer tokenizer(autoencoder);
  WorldModel world_model(options.world_model);
  result.world_model_parameters = parameter_count(*world_model);
  const int repeats = options.repeats;

  for (const FrameSize& size : options.resolutions) {
    const torch::Tensor images = torch::rand({options.batch, 3, size.height, size.width}) * 2 - 1;
    torch::NoGradGuard no_grad;
    const torch::Tensor latents = tokenizer.encode(images);
    TokenizerTiming t;
    t.encode = time_calls(repeats, [&] { tokenizer.encode(images); });
    t.decode = time_calls(repeats, [&] { tokenizer.decode(latents); });
    t.decode_bfloat16 = time_calls(
        repeats, [&] { tokenizer.decode_values(latents, InferencePrecision::kBFloat16); });
    result.tokenizer.push_back(t);
  }

  for (const FrameSize& size : options.resolutions) {
    WorldModelTiming t;
    t.latent = tokenizer.latent_shape(size.height, size.width);
    const LatentShape& shape = t.latent;
    std::vector<std::int64_t> sizes{options.batch, shape.channels, shape.height, shape.width};
    if (options.world_model.history() > 1)
      sizes.insert(sizes.begin() + 1, options.world_model.history());
    const torch::Tensor history = torch::randn(sizes);
    const torch::Tensor target =
        torch::randn({options.batch, shape.channels, shape.height, shape.width});
    world_model->train();
    t.forward_backward = time_calls(repeats, [&] {
      world_model->zero_grad();
      torch::mse_loss(world_model(history).next_latent, target).backward();
    });
    t.forward = time_calls(repeats, [&] {
      torch::NoGradGuard no_grad;
      world_model(history);
    });
    result.world_model.push_back(t);
  }
  return result;
}

}  // namespace wmfc::bench

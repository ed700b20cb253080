# The paper protocol in the latent space of the paper's own tokenizer, NVIDIA's frozen
# Cosmos-0.1-Tokenizer-CI16x16 (docs/models.md), instead of the native one. Needs NVIDIA's weights,
# converted once where they are:
#   python3 scripts/convert_cosmos.py encoder.jit decoder.jit models/cosmos_ci16x16.safetensors
# then (paths relative to the working folder; the config's own paths to this file):
#   wmfc encode    -c experiments/paper_cosmos.yaml
#   wmfc train     -c experiments/paper_cosmos.yaml --set train.class=success --set train.out=runs/paper_cosmos/success
#   wmfc train     -c experiments/paper_cosmos.yaml --set train.class=failure --set train.out=runs/paper_cosmos/failure
#   wmfc calibrate -c experiments/paper_cosmos.yaml
#   wmfc eval      -c experiments/paper_cosmos.yaml --quantile 0.9 0.95 1.0
# No `wmfc tokenizer train`: the tokenizer is frozen as released. On 2 CPU cores the composite
# loss (which decodes every prediction through the 48 M-parameter decoder) costs hours per
# epoch; `train.objective: latent` (below) trains on the latent term alone, nothing decoded
# (docs/models.md gives the figures). `--set train.objective=composite` runs the paper's loss.
base: paper.yaml

tokenizer:
  backend: cosmos
  cosmos:
    weights: ../models/cosmos_ci16x16.safetensors   # scripts/convert_cosmos.py's output

cache:
  dir: ../runs/paper_cosmos/cache   # latents of another tokenizer: a cache of their own

train:
  objective: latent

calibration:
  success_run: ../runs/paper_cosmos/success
  failure_run: ../runs/paper_cosmos/failure
  bands: ../runs/paper_cosmos/bands.json

eval:
  out: ../runs/paper_cosmos/eval

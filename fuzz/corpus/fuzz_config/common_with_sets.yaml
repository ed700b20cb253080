# Settings shared by every stage of the main job (DESIGN §4). Paths are relative to this file.
# success.yaml, failure.yaml and tokenizer.yaml inherit it with `base: common.yaml`; any key can be
# overridden on the command line: --set train.lr=0.0005
seed: 0

data:
  manifest: ../data/gauges/manifest.yaml  # written by `wmfc synth --scale paper --out data/gauges`
  resolution: [256, 144]                  # model resolution [width, height] (the paper's low-res run)
  skip: 1                                 # keep every skip-th frame
  trim_frames: 100                        # equal-length trajectories (10 s at 10 fps)

cache:
  dir: ../runs/paper/cache                # latent cache, keyed by tokenizer and video hashes
  fp16: false

tokenizer:
  backend: native
  checkpoint: ../runs/paper/tokenizer/tokenizer.pt
  native:
    latent_channels: 16

world_model:
  width: 48
  depth: 2
  history: 1        # k = 1: ẑ_{t+1} = z_t + f(z_t), as in the paper
  residual: true

loss:               # L = L_rec + max(0, L_rec − L_cross + m) + 0.5·L_hyb
  cross_mode: hinge
  hybrid_weight: 0.5

train:
  epochs: 10
  batch_size: 32
  lr: 0.001
  weight_decay: 0.0001
  clip: {mode: norm, value: 1.0}
  early_stopping: {patience: 15, min_delta: 0.00001}
  workers: {train: 3, val: 1}

#@set
train.lr=0.002
data.resolution=[128,64]
tokenizer.native.widths=[16,24,32]
calibration.metrics=[latent_pred_error, mahalanobis]

# The U-net (width 64, bottleneck 128), residual ẑ = z_t + W(z_{t-1}, z_t), trained on the
# latent term alone (at most 60 epochs; early stopping ends it before).
base: _base.yaml
world_model:
  width: 64
  bottleneck_width: 128
  residual: true
  history: 2
train:
  objective: latent
  epochs: 60

# The flat residual net of common.yaml (width 48, no bottleneck), one latent of history: the
# default, composite loss, 10 epochs.
base: _base.yaml
world_model:
  width: 48
  bottleneck_width: 0
  residual: true
  history: 1

# The direct U-net with one latent of history, ẑ = W(z_t).
base: unet_dir_k2.yaml
world_model:
  history: 1

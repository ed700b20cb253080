# The direct U-net (unet_dir_k2) on the videos of unet_res_k2_pool, 20 epochs.
base: unet_res_k2_pool.yaml
world_model:
  residual: false

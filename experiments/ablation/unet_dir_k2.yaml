# The U-net of unet_res_k2.yaml in the direct form, ẑ = W(z_{t-1}, z_t).
base: unet_res_k2.yaml
world_model:
  residual: false

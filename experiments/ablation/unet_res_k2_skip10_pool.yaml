# Pairs a second apart (every 10th frame: 10 kept frames), the horizon at which a success
# converges on the gauge and a failure does not; otherwise as unet_res_k2_skip5_pool.
base: unet_res_k2_skip5_pool.yaml
data:
  skip: 10
  trim_frames: 10

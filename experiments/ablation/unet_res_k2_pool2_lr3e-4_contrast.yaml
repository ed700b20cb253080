# Twice the videos of unet_res_k2_pool_lr3e-4_contrast: those of a third data set (seed 9,
# data/extra) join them in data/pooled2, at the same number of steps (10 epochs).
base: unet_res_k2_pool_lr3e-4_contrast.yaml
data:
  manifest: ../../data/pooled2/manifest.yaml
train:
  epochs: 10

# Twice those videos again (seeds 10 and 11 as well: data/pooled3), at the same number of steps
# (5 epochs).
base: unet_res_k2_pool2_lr3e-4_contrast.yaml
data:
  manifest: ../../data/pooled3/manifest.yaml
train:
  epochs: 5

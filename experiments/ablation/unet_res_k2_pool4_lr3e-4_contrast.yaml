# Twice the videos of the _pool3 variant again (seeds 12 to 15 as well: data/pooled4) at 5
# epochs, the steps of the 10-epoch _pool3 row.
base: unet_res_k2_pool3_lr3e-4_contrast.yaml
data:
  manifest: ../../data/pooled4/manifest.yaml
train:
  epochs: 5

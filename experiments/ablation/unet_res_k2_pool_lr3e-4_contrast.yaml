# Outlier exposure (train.contrast): each model also sees the other class's train pairs after
# their onset and is pushed to predict them no better than twice persistence.
base: unet_res_k2_pool_lr3e-4.yaml
train:
  contrast:
    weight: 1

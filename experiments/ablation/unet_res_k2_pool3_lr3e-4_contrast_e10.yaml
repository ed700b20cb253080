# unet_res_k2_pool3_lr3e-4_contrast at twice the steps (10 epochs).
base: unet_res_k2_pool3_lr3e-4_contrast.yaml
train:
  epochs: 10

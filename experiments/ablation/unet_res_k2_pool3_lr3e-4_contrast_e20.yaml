# unet_res_k2_pool3_lr3e-4_contrast at four times the steps (20 epochs).
base: unet_res_k2_pool3_lr3e-4_contrast.yaml
train:
  epochs: 20

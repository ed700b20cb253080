# unet_res_k2_pool at lr 3e-4: the pooled failure model at 1e-3 collapsed to persistence in its
# second epoch (studies/notebook.md).
base: unet_res_k2_pool.yaml
train:
  lr: 0.0003

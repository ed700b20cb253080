# Pairs 0.5 s apart (every 5th frame: 20 kept frames of the 10 s videos), so that a pair carries
# where the camera goes, on the pooled videos, at lr 3e-4 and at most 60 epochs.
base: unet_res_k2_pool_lr3e-4.yaml
data:
  skip: 5
  trim_frames: 20
train:
  epochs: 60

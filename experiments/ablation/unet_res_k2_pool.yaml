# unet_res_k2 on about 5.6 times the training pairs: the train, val and calib videos of the
# selection set join the train split (studies/pool_training_videos.py; studies/ablation.sh makes
# data/pooled when it is missing). A stated budget of 20 epochs.
base: unet_res_k2.yaml
data:
  manifest: ../../data/pooled/manifest.yaml
train:
  epochs: 20

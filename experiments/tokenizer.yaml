# The native tokenizer, trained once on unlabelled frames of the train split (all classes) and
# then frozen: `wmfc tokenizer train --config experiments/tokenizer.yaml`.
base: common.yaml
loss:
  # The tokenizer's reconstruction loss: MSE-led. With equal SSIM weight the untrained autoencoder
  # settles on a flat, contrast-matched output (SSIM ~0.54, PSNR ~11 dB) and stops learning.
  ssim_weight: 0.1
train:
  out: ../runs/paper/tokenizer
  epochs: 12
  batch_size: 16
  lr: 0.0005        # 0.002 diverges without normalisation layers
  schedule: {kind: cosine, min_lr: 0.00005}
  frame_stride: 2   # every 2nd frame: neighbours at 10 fps are nearly identical

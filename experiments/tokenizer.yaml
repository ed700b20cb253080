# The native tokenizer, trained once on unlabelled frames of the train split (all classes) and
# then frozen: `wmfc tokenizer train --config experiments/tokenizer.yaml`.
base: common.yaml
train:
  out: ../runs/paper/tokenizer
  epochs: 12
  batch_size: 16
  lr: 0.002
  schedule: {kind: cosine, min_lr: 0.0001}

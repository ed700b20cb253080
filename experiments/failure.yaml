# The world model of known failures (out of view, occlusion, wide angle).
base: common.yaml
train:
  class: failure
  out: ../runs/paper/failure

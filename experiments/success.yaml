# The world model of successful inspections.
base: common.yaml
train:
  class: success
  out: ../runs/paper/success

base: base.yaml
train: {lr: 0.01}
#@base
base: base.yaml
seed: 1

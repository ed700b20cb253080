# What every ablation variant shares (studies/ablation.sh, studies/README.md): the configuration
# of the main job (paper.yaml: common.yaml with its calibration and eval sections) on the
# paper-scale data set and the tokenizer and latent cache of `reproduce.sh --paper` at 256x144.
# A variant inherits this file (or another variant) and sets what it changes. Paths are relative
# to this file.
base: ../paper.yaml

data:
  manifest: ../../data/paper/manifest.yaml
  resolution: [256, 144]

cache:
  dir: ../../runs/paper/256x144/cache

tokenizer:
  checkpoint: ../../runs/paper/256x144/tokenizer/tokenizer.pt

base: main.yaml
seed: 3

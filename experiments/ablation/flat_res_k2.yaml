# The flat residual net with two latents of history, trained on the latent term alone (at most
# 60 epochs; early stopping ends it before).
base: flat_res_k1.yaml
world_model:
  history: 2
train:
  objective: latent
  epochs: 60

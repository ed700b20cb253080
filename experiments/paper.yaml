# The paper's configuration (DESIGN §4): conformal bands from the two trained world models
# (success.yaml, failure.yaml), one threshold per trajectory (a constant band, the one-sided
# test), then the hybrid decision on the test split. The main job's default detector,
# detector.yaml, is this file with another band, test and detector; the main job reports this
# configuration beside it, with the latent prediction error (the paper's score).
#   wmfc calibrate --config experiments/paper.yaml
#   wmfc eval --config experiments/paper.yaml --quantile 0.9 0.95 1.0
base: common.yaml

calibration:
  success_run: ../runs/paper/success
  failure_run: ../runs/paper/failure
  bands: ../runs/paper/paper/bands.json
  quantiles: [0.90, 0.95, 1.00]
  quantile_method: empirical   # the detectors' η: the ceil(nq)-th calibration score, the paper's rule
                               # (1.00 = the maximum); `conformal`: ceil((n+1)q). The coverage table
                               # always uses the conformal η.
  stats_split: train           # μ, Σ̂, PCA from each model's training split; `calib` = the paper
  pca_dims: 64
  latent_std_window: 8
  tokenizer_precision: auto    # decode and perceptual features in bfloat16 where the CPU computes it natively (`wmfc info`)

eval:
  out: ../runs/paper/paper/eval
  quantiles: [0.90, 0.95, 1.00]
  detection_quantile: 0.95     # the paper's detection-time table
  # The paper's accuracy tables read both detectors over the whole trajectory (OOD needs both
  # to fire, at any time); `detection` reads the class at the first firing k̂ (docs/calibration.md).
  class_at: end

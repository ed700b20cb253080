# The default detector (docs/calibration.md, "The default detector"): the candidate that
# studies/detector_choice.sh chose on a selection set of the site (video seed 1), never on the
# test split, from the band shapes, tests, scores and combinations it was given (notebook: "The
# default detector"). The main job (`./scripts/reproduce.sh`) calibrates and evaluates with it;
# the paper's configuration (experiments/paper.yaml: the latent prediction error alone, a
# constant band, the one-sided test) is reported beside it.
#   wmfc calibrate --config experiments/detector.yaml
#   wmfc eval --config experiments/detector.yaml --quantile 0.9 0.95 1.0
base: paper.yaml

calibration:
  bands: ../runs/paper/bands.json
  band: functional   # per pair μ_t + h·σ_t of the class's training videos
  test: two_sided    # a score below the band leaves it too
  band_window: 60    # the band compares the mean of the last 60 pairs (6 s at 10 fps)
  reader_resolution: source  # the reader reads the camera's frames, not the models' 256x144
  # Every score of the paper and beyond, so that each has its row under the same band; the
  # gauge reader's confidence reads every frame (docs/reader.md).
  metrics: [reconstruction_error, latent_pred_error, latent_std, mahalanobis, pca_residual,
            l2_to_mean, cosine_to_mean, training_loss, latent_pred_ratio, knn_distance, reader,
            frame_stats]

eval:
  out: ../runs/paper/eval
  # Per class, the min-P combination of the scores' conformal p-values, calibrated on the
  # class's calibration videos itself (docs/calibration.md, "Combining scores"). The detector's:
  # the frame statistics see a change of the image itself (light, contrast, sharpness); the
  # reader, whether the gauge can be read. The second row, with the latent prediction error
  # (blur and poor light lower it), was the default before the reader read the camera's frames;
  # the third, the default before the band window.
  combinations: ["minp(frame_stats+reader)", "minp(frame_stats+reader+latent_pred_error)",
                 "minp(reader+latent_pred_error)"]
  detector: minp(frame_stats+reader)

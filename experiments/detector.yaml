# The default detector (docs/calibration.md, "The default detector"): the candidate that
# studies/detector_choice.sh chose on a selection set of the site (video seed 1), never on the
# test split, from the band shapes, tests, statistics, windows, frame-statistics tails, reader
# scores, scores, combinations and readings of (0,0) it was given (notebook: "The rim of the
# dial: a reading through an occluder", "The failures the default detector misses on the
# selection set"). The main job (`./scripts/reproduce.sh`) calibrates and
# evaluates with it; the paper's configuration (experiments/paper.yaml: the latent prediction
# error alone, a constant band, the one-sided test of the trajectory maximum) is reported
# beside it.
#   wmfc calibrate --config experiments/detector.yaml
#   wmfc eval --config experiments/detector.yaml --quantile 0.9 0.95 1.0
base: paper.yaml

calibration:
  bands: ../runs/paper/bands.json
  # The protocol's two best tie on every figure of the selection set: this band and the constant
  # one. The constant band's success band is outside during every video's approach (its gauge is
  # not read yet), so it would date a rejection from the video's first pair; the functional band
  # compares each pair with the class's training videos at the same time.
  band: functional        # per pair μ_t + h·σ_t of the class's training videos
  test: one_sided         # each score's tail that speaks against the class
  band_statistic: last    # a band tests the state the video ends in, not its extremes
  band_window: 30         # that state: the mean of the last 30 pairs (3 s at 10 fps)
  band_reference: pair    # pair t against the calibration videos at pair t, not at their end:
                          # the same class at the end, a firing dated by like against like
  reader_resolution: source  # the reader reads the camera's frames, not the models' 256x144
  frame_stats_tail: 30    # the frame statistics' μ and Σ̂: each training video's last 30
                          # frames, mostly its final hold, the state the band tests
  reader_rim: true        # the reader's confidence weighed by the share of the dial's rim that
                          # shows: a needle read past an occluder counts for less
  # Every score of the paper and beyond, so that each has its row under the same band; the
  # gauge reader's two scores read every frame (docs/reader.md).
  metrics: [reconstruction_error, latent_pred_error, latent_std, mahalanobis, pca_residual,
            l2_to_mean, cosine_to_mean, training_loss, latent_pred_ratio, knn_distance, reader,
            reader_directed, frame_stats]

eval:
  out: ../runs/paper/eval
  # Per class, the Bonferroni combination of two scores' conformal p-values (docs/calibration.md,
  # "Combining scores"). The detector's: the frame statistics see a change of the image itself
  # (light, contrast, sharpness); the reader's confidence turned against each class
  # (reader_directed) whether the gauge can be read: the success band fires on a gauge that
  # cannot, the failure band on one that can. The second row is the same pair under the Cauchy
  # rule (min-P ranks whole calibration trajectories and takes no per-pair bands).
  combinations: ["bonferroni(frame_stats+reader_directed)", "cauchy(frame_stats+reader_directed)"]
  detector: bonferroni(frame_stats+reader_directed)
  # A video inside both bands conforms to both classes' calibration videos: it is read as a
  # failure (the robot records the gauge and comes back) rather than as the class of the
  # larger p-value, which would take an unread gauge for read. Still counted as undecided.
  undecided: failure

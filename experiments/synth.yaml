# The gauge-inspection simulator: `wmfc synth --config experiments/synth.yaml --out DIR`.
# docs/simulator.md explains every key; values here are the defaults.
seed: 20240611                  # the site's seed (its stations), and the videos' unless video_seed

synth:
  scale: paper                  # paper (257 videos) | quick (81) | micro (9 short ones)
  regime: site                  # site: every video inspects one of the site's stations (the paper's
                                #   data); new_scenes: every video a new scene, none of the site's
                                #   (the unseen-site set). docs/simulator.md, "Sites"
  video_seed: -1                # the videos' seed (-1 = seed): another value, the same site inspected again
  resolution: [640, 360]        # [1200, 700] is the paper's camera
  fps: 10
  duration_s: 10
  video_format: mp4             # mp4 | avi | png (a folder of frames per video)
  severity_exponent: 2          # severity = u^2, u uniform: subtle cases are common
  wide_angle_max_deg: 75        # view angle of the most severe wide_angle video
  contact_sheet_videos: 3       # videos per scenario on --contact-sheet

  scenarios:                    # failure / OOD videos cycle through these lists
    failure: [out_of_view, occlusion, wide_angle]
    ood: [shadow, glare, blur, low_light]

  photos:                       # photo-backed scenes; relative paths are from this file
    folder: assets/real-gauges
    circles: assets/real-gauges/dials.csv
    fraction: 0.3               # share of the site's stations on a real photo (new_scenes: of
                                #   each class's videos); 0 = procedural only

  onset:                        # when an observer can tell the class (fractions of frame height)
    central_fraction: 0.15      # success: dial centre this close to the frame centre,
    readable_size: 0.15         #   dial radius at least this,
    edge_margin: 0.02           #   whole dial inside the frame with this margin,
    success_max_angle_deg: 35   #   and seen at no more than this angle
    hidden_fraction: 0.10       # out_of_view: PTZ at its end stop, more than this of the dial outside
    occluded_fraction: 0.20     # occlusion: this much of the dial covered ...
    needle_occluded_fraction: 0.5  # ... or this much of the needle
    wide_angle_deg: 45          # wide_angle: view angle at least this
    ood_strength: 0.6           # OOD: perturbation strength at least this (stronger than any mild nuisance)
    judge_visible: 0.5          # dial fraction in view needed to judge occlusion/angle/shadow/glare

  nuisance:                     # on every video, whatever its class
    read_noise_min: 1.0         # sensor noise std (8-bit levels at 360 px height)
    read_noise_max: 4.0
    jpeg_rate: 0.5              # share of videos JPEG-compressed before the mp4 encoder (all are mp4)
    jpeg_quality_min: 40        # their JPEG quality range (max 0 = never)
    jpeg_quality_max: 90
    exposure_drift: 0.08        # slow auto-exposure drift amplitude
    vignette_max: 0.35
    minor_occluder_rate: 0.2    # small object near the dial covering < 6 % of it
    background_shadow_rate: 0.15  # a shadow crossing the scene but not the dial
    motion_blur: true           # blur from camera motion within the exposure
    mild_condition_rate: 0.4    # success videos with one mild shadow, glare, blur or dimming ...
    mild_condition_max: 0.45    # ... of at most this strength (still readable: checked)

  readability:                  # the gauge reader on each video's last second (labels follow it)
    tolerance: 0.02             # angle error allowed, fraction of the scale's sweep
    window_s: 1.0               # the end of the video that is read (after the onset)
    success_min_share: 0.8      # a success reads right on at least this share (and its last frame)
    failure_max_share: 0.2      # a failure / OOD case on at most this share (and not its last frame)
    enforce: true               # redraw videos whose label and readability disagree
    reader:                     # wmfc read's defaults
      max_view_angle_deg: 45
      min_radius_px: 16
      edge_margin_px: 2
      min_contrast: 10
      min_snr: 6
      min_confidence: 0.3

  scales:                       # stations: the site's (default: min(train success, train failure),
                                #   so every station is trained in both classes)
    paper:
      stations: 14              # the most the paper's 14 + 14 training videos allow
      train: {success: 14, failure: 14}
      val:   {success: 6,  failure: 6}
      calib: {success: 45, failure: 37}
      test:  {success: 45, failure: 37, ood: 53}
    quick:
      stations: 2               # one per environment: 2 training successes allow no more
      train: {success: 2, failure: 3}
      val:   {success: 1, failure: 1}
      calib: {success: 30, failure: 30} # the fewest with which the default detector can fire at q = 0.9
      test:  {success: 5, failure: 4, ood: 5}
    micro:
      stations: 1
      duration_s: 2
      resolution: [320, 180]
      train: {success: 1, failure: 1}
      val:   {success: 1, failure: 1}
      calib: {success: 1, failure: 1}
      test:  {success: 1, failure: 1, ood: 1}

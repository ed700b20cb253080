format_version: 1
videos:
  - {id: v000, path: videos/v000.mp4, class: success, split: train, fps: 10, onset_s: 0.5, scenario: success}
  - {id: v001, path: videos/v001.mp4, class: failure, split: train, fps: 10, onset_s: 0.59999999999999998, scenario: out_of_view, severity: 0.104}
  - {id: v002, path: videos/v002.mp4, class: success, split: val, fps: 10, onset_s: 0.20000000000000001, scenario: success}
  - {id: v003, path: videos/v003.mp4, class: failure, split: val, fps: 10, onset_s: 1.3999999999999999, scenario: occlusion, severity: 0.050000000000000003}
  - {id: v004, path: videos/v004.mp4, class: success, split: calib, fps: 10, onset_s: 0.90000000000000002, scenario: success}
  - {id: v005, path: videos/v005.mp4, class: failure, split: calib, fps: 10, onset_s: 0, scenario: wide_angle, severity: 0.97999999999999998}
  - {id: v006, path: videos/v006.mp4, class: success, split: test, fps: 10, onset_s: 1.5, scenario: success}
  - {id: v007, path: videos/v007.mp4, class: failure, split: test, fps: 10, onset_s: 0.80000000000000004, scenario: out_of_view, severity: 0.025999999999999999}
  - {id: v008, path: videos/v008.mp4, class: ood, split: test, fps: 10, onset_s: 1.5, scenario: shadow, severity: 0.999}

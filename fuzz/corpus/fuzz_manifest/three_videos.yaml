format_version: 1
videos:
  - {id: s000, path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 4.2, scenario: success, severity: 0.31}
  - {id: f000, path: videos/b.avi, class: failure, split: calib, fps: 10, onset_s: 2}
  - {id: o000, path: frames/c, class: ood, split: test, fps: 5, onset_s: 0, scenario: glare}

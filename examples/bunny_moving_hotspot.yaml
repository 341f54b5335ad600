# A hot spot that moves over the Stanford bunny (bundled, metres) during 100 s: from the tail over the back to
# the head (a moving gaussian: its centre travels the path at `speed` metres per second from t = 0 and stops at
# its end), over a faint uniform background. Every step of the plan is held against the utility of its time,
# so the camera follows the hot spot (the clairvoyant plan: it knows the future):
#   emmd plan --spec examples/bunny_moving_hotspot.yaml --robot drone -o drone.csv --json
# Replanned online, 10 poses executed of each 30-pose window:
#   emmd replan --spec examples/bunny_moving_hotspot.yaml --robot drone --simulate 100 --execute 10 --window 30 -o online.csv
domain:
  mesh: ../sample_meshes/bunny.ply          # relative to this file
utility:
  - {type: uniform, weight: 0.05}
  - {type: gaussian, sigma: 0.025, weight: 1.0, path: [[0.05, 0.10, -0.02], [-0.01, 0.17, 0.0], [-0.07, 0.15, 0.02]], speed: 0.0016}
sampling: {count: 1500}
horizon: 100

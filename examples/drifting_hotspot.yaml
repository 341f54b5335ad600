# A hot spot drifting across the unit square during 400 s (a moving gaussian: its centre travels the path at
# `speed` domain units per second from t = 0 and stops at its end), over a faint uniform background.
# Clairvoyant plan (every step against the utility of its time):
#   emmd plan --spec examples/drifting_hotspot.yaml -o clairvoyant.csv --json
# Replanned online, 10 steps executed of each 50-step window:
#   emmd replan --spec examples/drifting_hotspot.yaml --simulate 400 --execute 10 --window 50 -o online.csv --json
domain: {box: {lo: [0, 0], hi: [1, 1]}}
utility:
  - {type: uniform, weight: 0.002}
  - {type: gaussian, sigma: 0.08, weight: 1.0, path: [[0.15, 0.5], [0.85, 0.5]], speed: 0.00175}
horizon: 400

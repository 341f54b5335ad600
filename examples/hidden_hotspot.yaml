# A hot spot nobody knows of until the robot comes within `reveal_radius` of it, over a uniform background.
# Clairvoyant plan (knows the hot spot from the start):
#   emmd plan --spec examples/hidden_hotspot.yaml -o clairvoyant.csv --json
# Replanned online from the corner (0.1, 0.1): covers the box uniformly until a state executed within 0.15 of (0.78, 0.74) reveals it,
# then the windows weight it (--json lists the term revealed and the executed step):
#   emmd replan --spec examples/hidden_hotspot.yaml --simulate 300 --execute 10 --window 50 -o online.csv --json
domain: {box: {lo: [0, 0], hi: [1, 1]}}
utility:
  - {type: uniform, weight: 0.05}
  - {type: gaussian, center: [0.78, 0.74], sigma: 0.07, weight: 1.0, reveal_radius: 0.15}
robot: {start: [0.1, 0.1]}
horizon: 300

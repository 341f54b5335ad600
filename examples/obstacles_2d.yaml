# A ground robot's yard: two hot spots behind a wall, an L-shaped shed (a non-convex polygon) and a
# geofence with a notch; every segment of the plan stays out of the zones and inside the fence.
# Run:  emmd plan --spec examples/obstacles_2d.yaml --horizon 150 -o yard.csv --preview yard.png --json
domain:
  box: {lo: [0, 0], hi: [40, 30]}          # metres
utility:
  - {type: uniform, weight: 0.2}
  - {type: gaussian, center: [8, 15], sigma: 3, weight: 1}
  - {type: gaussian, center: [32, 15], sigma: 3, weight: 1}
keep_out:
  - box: {lo: [19, 4], hi: [21, 26]}                                        # a wall
  - prism: {polygon: [[26, 22], [36, 22], [36, 28], [34, 28], [34, 24], [26, 24]]}  # an L-shaped shed
geofence: {polygon: [[1, 1], [39, 1], [39, 29], [24, 29], [20, 27.5], [16, 29], [1, 29]]}
robot:
  start: [2, 2]
  max_step: 1.0                             # metres per step
  dt: 1.0

# The non-uniform bunny of the comparison: the upward-facing surface (+y) and the head count more.
domain:
  mesh: ../sample_meshes/bunny.ply
utility:
  - {type: uniform, weight: 0.2}
  - {type: cone, direction: [0, 1, 0], half_angle: 0.7, weight: 1.0}
  - {type: gaussian, center: [-0.06, 0.15, 0.0], sigma: 0.03, weight: 2.0}
sampling: {count: 2000}

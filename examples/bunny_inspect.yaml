# Inspect the Stanford bunny (bundled, metres), looking mostly at its upward-facing
# surface (the bunny's "up" is +y) and at its head.
# Run:  emmd plan --spec examples/bunny_inspect.yaml -o bunny.npz --preview bunny.png
domain:
  mesh: ../sample_meshes/bunny.ply          # relative to this file
utility:
  - {type: uniform, weight: 0.3}
  - {type: cone, direction: [0, 1, 0], half_angle: 0.8, weight: 1.0}   # normals within 0.8 rad of +y
  - {type: gaussian, center: [-0.06, 0.15, 0.0], sigma: 0.025, weight: 2.0}
sampling:
  count: 2000
  standoff: 0.02                            # fly 2 cm off the surface, along the normals
robot:
  max_step: 0.012
horizon: 250

# Two Franka Pandas face each other across a 0.25 m box and inspect it in one time average: arm 0's base is
# the frame, arm 1 stands 1.1 m away turned half round; every two links stay --min-separation apart (0.2 m by
# default) at every configuration along every joint step (certified by the verdict).
# Run:  emmd plan --spec examples/panda_pair.yaml --robot panda --agents 2 -o pair.csv --json
domain:
  mesh: box_025.stl                 # a 0.25 m cube centred on its own origin (metres)
robot:
  object_pose: [0.55, 0.0, 0.2, 1, 0, 0, 0]   # the box in arm 0's base frame
  bases:                                      # each arm's base pose in that frame: x, y, z, qw, qx, qy, qz
    - [0.0, 0.0, 0.0, 1, 0, 0, 0]
    - [1.1, 0.0, 0.0, 0, 0, 0, 1]             # turned 180 degrees about z, facing arm 0
  dt: 0.1
  camera_offset: [0.0, 0.0, 0.05]
utility:                            # both vertical faces that face an arm, and the top
  - {type: uniform, weight: 0.05}
  - {type: cone, direction: [0, 0, 1], half_angle: 0.3, weight: 1.0}
  - {type: cone, direction: [-1, 0, 0], half_angle: 0.3, weight: 1.0}
  - {type: cone, direction: [1, 0, 0], half_angle: 0.3, weight: 1.0}
sampling: {count: 2000, standoff: 0.15}
horizon: 100

# A Franka Panda with a wrist camera inspects two faces of a 0.25 m box in front of it.
# Run:  emmd plan --spec examples/panda_box.yaml --robot panda -o panda.csv --preview panda.png
domain:
  mesh: box_025.stl                 # a 0.25 m cube centred on its own origin (metres)
robot:
  object_pose: [0.55, 0.0, 0.2, 1, 0, 0, 0]   # x, y, z, qw, qx, qy, qz in the robot base frame
  dt: 0.1                           # seconds per step: joint velocity limits become rad per step
  camera_offset: [0.0, 0.0, 0.05]   # camera 5 cm beyond the flange, looking along the flange z axis
  # start: [0, -0.785, 0, -2.356, 0, 1.571, 0.785]   # the default ready pose (radians)
utility:                            # faces of interest: the top (+z) and the side facing the robot (-x)
  - {type: uniform, weight: 0.05}
  - {type: cone, direction: [0, 0, 1], half_angle: 0.3, weight: 1.0}
  - {type: cone, direction: [-1, 0, 0], half_angle: 0.3, weight: 1.0}
sampling: {count: 2000, standoff: 0.15}     # camera 15 cm from the surface
horizon: 100

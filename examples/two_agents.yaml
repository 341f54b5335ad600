# Two robots share one time average over the bundled CAD part (units of the file).
# Run:  emmd plan --spec examples/two_agents.yaml -o part.csv
domain:
  mesh: ../sample_meshes/featuretype.STL
robot:
  agents: 2
  start: [[-3.0, -1.5, 1.8], [3.0, 1.5, 1.8]]   # one start per agent (the part spans x -2.5..2.5, y -1.25..1.25, z 0..1.375)
sampling: {count: 2000, standoff: 0.3}
horizon: 120

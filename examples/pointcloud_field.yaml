# Weight a scanned point cloud by one of its per-point properties.
# points: a PLY without faces (or a CSV with extra columns); 'quality' must be one of its
# vertex properties (or CSV column names). Values must be non-negative.
domain:
  points: scan.ply
utility:
  - {type: field, name: quality, weight: 1.0}
  - {type: uniform, weight: 0.1}
horizon: 150

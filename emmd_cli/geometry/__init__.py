"""Geometry queries on meshes and paths: exact point/segment-to-triangle distances (:mod:`.proximity`),
clearance constraints (:mod:`.clearance`), ray casts for occlusion (:mod:`.visibility`), the camera sensor
model (:mod:`.sensor`), occlusion-aware viewpoints (:mod:`.viewpoints`), polylines (:mod:`.polyline`) and
rotations (:mod:`.lie`). Lengths in the mesh's units, angles in radians, quaternions ``qw,qx,qy,qz``."""

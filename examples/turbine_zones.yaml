# A drone or a gimballed multirotor inspects the bundled wind turbine (148 m) without flying near the
# tower's base and never below 8 m: a keep-out cylinder round the base and a geofence with an altitude floor.
# Run:  emmd plan wind_turbine --spec examples/turbine_zones.yaml --robot drone --horizon 100 \
#           -o turbine.csv --preview turbine.png --json
#       emmd plan wind_turbine --spec examples/turbine_zones.yaml --robot multirotor --horizon 100 \
#           --max-speed 12 --max-climb-rate 5 --max-accel 4 -o mission.csv --json
domain:
  mesh: wind_turbine
keep_out:
  - cylinder: {center: [3.75, 0], radius: 10, z: [-10, 30]}   # round the tower base, up to 30 m
geofence:
  polygon: [[-60, -80], [80, -80], [80, 80], [-60, 80]]
  z: [8, 190]                                                 # the altitude floor and ceiling

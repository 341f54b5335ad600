"""Missions in and out: a plan as the files autopilots, GIS and ROS read (``emmd export``), georeferenced
(:mod:`.georef`), and read back (:mod:`.readers`). One module a format family: :mod:`.qgc` (QGroundControl
``.plan``, MAVLink ``.waypoints``), :mod:`.dji` (DJI WPML ``.kmz``, Google Earth ``.kml``), :mod:`.litchi`,
:mod:`.geojson`, :mod:`.ros2` (ROS 2 bags); :mod:`.mission` is what they all write.
"""

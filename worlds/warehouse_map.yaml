# A map world: the obstacles come from a ROS map_server map (YAML + PGM) instead of polygons.
# Unknown (grey) pixels are obstacles unless "unknown: free" is given.
name: warehouse-map
map: maps/warehouse.yaml
start: [1.2, 11.4, 0.0]
goal: [26.5, 2.5, 0.0]
robot:
  radius: 0.2
  wheelbase: 0.35
  max_steering_deg: 35
safety_margin: 0.2

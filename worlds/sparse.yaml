# sparse: the paper's sparse-obstacle scenario (Results, Table I).
# A 12 m x 8 m open workspace with eight isolated convex polygons (triangles, quadrilaterals,
# a pentagon, a hexagon). The straight start-goal diagonal (12.2 m) is blocked by the pentagon and
# the quadrilateral near (8.5, 5.6); routes are about 12.5-14 m long.
# Units: metres, radians. Point Ackermann robot (L = 0.35 m, 35 deg), margin 0.2 m, lambda 10.
name: sparse
bounds: [0, 0, 12, 8]
safety_margin: 0.2
smoother: {lambda: 10.0}
robot: {radius: 0.0, wheelbase: 0.35, max_steering_deg: 35.0, max_speed: 1.0}
start: [0.8, 0.8, 0.5517]
goal: [11.2, 7.2, 0.5517]
obstacles:
  - [[2.4, 1.7], [4, 1.2], [3.5, 3]]
  - [[6.551, 4.009], [5.6, 4.7], [4.649, 4.009], [5.012, 2.891], [6.188, 2.891]]
  - [[8, 5], [9.2, 5.3], [8.9, 6.3], [7.8, 6]]
  - [[3.1, 5.6], [2.65, 6.379], [1.75, 6.379], [1.3, 5.6], [1.75, 4.821], [2.65, 4.821]]
  - [[9, 1.4], [10.4, 1.1], [10.6, 2.4], [9.5, 2.8]]
  - [[5.8, 6.2], [7, 6.5], [6.1, 7.3]]
  - [[11.164, 4.505], [10.395, 4.864], [10.036, 4.095], [10.805, 3.736]]
  - [[6.9, 1], [7.7, 0.8], [7.9, 2.2], [7.1, 2.6], [6.6, 1.8]]

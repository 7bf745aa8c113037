# parking: a 14 m x 9 m car park for a car-like robot with a rectangular footprint.
# Footprint 0.55 m x 0.3 m about the rear axle (circumradius 0.474 m), so the path keeps
# 0.2 + 0.474 = 0.674 m from everything. Two rows of parked cars (0.7 m x 1.2 m, 1.6 m bays) and a
# central island; the one free bay is at x = 6.6 in the lower row. A pillar 1.2 m from the island
# and from the left wall closes the west aisle for this robot (it would let a point robot pass),
# so the route runs east along the upper aisle, round the island's east end, back west along
# the lower aisle and turns nose-first into the free bay (about 20 m).
# Units: metres, radians. Margin 0.2 m, lambda 10.
name: parking
bounds: [0, 0, 14, 9]
safety_margin: 0.2
smoother: {lambda: 10.0}
robot:
  footprint:
  - [-0.1, -0.15]
  - [0.45, -0.15]
  - [0.45, 0.15]
  - [-0.1, 0.15]
  wheelbase: 0.35
  max_steering_deg: 35.0
  max_speed: 1.0
start: [0.9, 6.35, 0.0]
goal: [6.6, 1.0, -1.5708]
obstacles:
  - [[1.45, 0.3], [2.15, 0.3], [2.15, 1.5], [1.45, 1.5]]
  - [[1.45, 7.5], [2.15, 7.5], [2.15, 8.7], [1.45, 8.7]]
  - [[3.05, 0.3], [3.75, 0.3], [3.75, 1.5], [3.05, 1.5]]
  - [[3.05, 7.5], [3.75, 7.5], [3.75, 8.7], [3.05, 8.7]]
  - [[4.65, 0.3], [5.35, 0.3], [5.35, 1.5], [4.65, 1.5]]
  - [[4.65, 7.5], [5.35, 7.5], [5.35, 8.7], [4.65, 8.7]]
  - [[6.25, 7.5], [6.95, 7.5], [6.95, 8.7], [6.25, 8.7]]
  - [[7.85, 0.3], [8.55, 0.3], [8.55, 1.5], [7.85, 1.5]]
  - [[7.85, 7.5], [8.55, 7.5], [8.55, 8.7], [7.85, 8.7]]
  - [[9.45, 0.3], [10.15, 0.3], [10.15, 1.5], [9.45, 1.5]]
  - [[9.45, 7.5], [10.15, 7.5], [10.15, 8.7], [9.45, 8.7]]
  - [[11.05, 0.3], [11.75, 0.3], [11.75, 1.5], [11.05, 1.5]]
  - [[11.05, 7.5], [11.75, 7.5], [11.75, 8.7], [11.05, 8.7]]
  - [[12.65, 0.3], [13.35, 0.3], [13.35, 1.5], [12.65, 1.5]]
  - [[12.65, 7.5], [13.35, 7.5], [13.35, 8.7], [12.65, 8.7]]
  - [[3, 3.8], [11, 3.8], [11, 5.2], [3, 5.2]]
  - [[1.2, 4.2], [1.8, 4.2], [1.8, 4.8], [1.2, 4.8]]

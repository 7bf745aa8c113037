# narrow_passage: the paper's narrow-passage scenario (Results, Table II).
# A 16 m x 8 m hall cut by two 0.4 m thick walls, each with one 0.7 m wide passage (the margin
# zone leaves a 0.3 m wide channel for the reference point: 2 x 0.2 m margin + 0.3 m). The
# passages are offset (wall 1 at x = 5.0-5.4 open at y = 5.6-6.3, wall 2 at x = 10.6-11.0 open
# at y = 1.7-2.4), so the route is an S: up to the first passage, down to the second, up to the
# goal; about 19-22 m, with turns at the curvature limit 2.0 1/m next to each passage.
# Units: metres, radians. Point Ackermann robot (L = 0.35 m, 35 deg), margin 0.2 m, lambda 10.
name: narrow_passage
bounds: [0, 0, 16, 8]
safety_margin: 0.2
smoother: {lambda: 10.0}
robot: {radius: 0.0, wheelbase: 0.35, max_steering_deg: 35.0, max_speed: 1.0}
start: [1.5, 1.5, 0.0]
goal: [14.5, 6.5, 0.0]
obstacles:
  - [[5, 0], [5.4, 0], [5.4, 5.6], [5, 5.6]]
  - [[5, 6.3], [5.4, 6.3], [5.4, 8], [5, 8]]
  - [[10.6, 0], [11, 0], [11, 1.7], [10.6, 1.7]]
  - [[10.6, 2.4], [11, 2.4], [11, 8], [10.6, 8]]
  - [[2.954, 4.954], [2.246, 4.954], [2.246, 4.246], [2.954, 4.246]]
  - [[8.55, 5.6], [8.275, 6.076], [7.725, 6.076], [7.45, 5.6], [7.725, 5.124], [8.275, 5.124]]
  - [[13.6, 4.1], [13.167, 3.35], [14.033, 3.35]]

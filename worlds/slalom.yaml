# slalom: five gates in a 24 m x 6 m lane.
# Each gate is a 0.25 m thick wall across the lane with a 1.2 m opening, the openings alternating
# high (centre y = 4.2) and low (centre y = 1.8) every 4 m, so the route must turn left, right,
# left, ... through every gate (about 26 m).
# Units: metres, radians. Point Ackermann robot (L = 0.35 m, 35 deg), margin 0.2 m, lambda 10.
name: slalom
bounds: [0, 0, 24, 6]
safety_margin: 0.2
smoother: {lambda: 10.0}
robot: {radius: 0.0, wheelbase: 0.35, max_steering_deg: 35.0, max_speed: 1.0}
start: [1.0, 3.0, 0.0]
goal: [23.0, 3.0, 0.0]
obstacles:
  - [[3.875, 0], [4.125, 0], [4.125, 3.6], [3.875, 3.6]]
  - [[3.875, 4.8], [4.125, 4.8], [4.125, 6], [3.875, 6]]
  - [[7.875, 0], [8.125, 0], [8.125, 1.2000000000000002], [7.875, 1.2000000000000002]]
  - [[7.875, 2.4], [8.125, 2.4], [8.125, 6], [7.875, 6]]
  - [[11.875, 0], [12.125, 0], [12.125, 3.6], [11.875, 3.6]]
  - [[11.875, 4.8], [12.125, 4.8], [12.125, 6], [11.875, 6]]
  - [[15.875, 0], [16.125, 0], [16.125, 1.2000000000000002], [15.875, 1.2000000000000002]]
  - [[15.875, 2.4], [16.125, 2.4], [16.125, 6], [15.875, 6]]
  - [[19.875, 0], [20.125, 0], [20.125, 3.6], [19.875, 3.6]]
  - [[19.875, 4.8], [20.125, 4.8], [20.125, 6], [19.875, 6]]

# office: an indoor floor, 16 m x 10 m, walls 0.1 m thick.
# Outer walls (overlapping at the corners), a 1.4 m corridor along y = 4.3-5.7, three rooms below
# it and four above, doors 1.0-1.6 m wide (room-to-corridor, and one between the two right-hand
# lower rooms), plus tables, a shelf and a round pillar-table. Walls meet in T-junctions, so the
# loader merges and splits them into convex pieces.
# Route (about 17 m): leave the lower-left room by its door, run east along the corridor, enter
# the upper-right room through its 1.2 m door and round the table to the goal.
# Units: metres, radians. Point Ackermann robot (L = 0.35 m, 35 deg), margin 0.2 m, lambda 10.
name: office
bounds: [0, 0, 16, 10]
safety_margin: 0.2
smoother: {lambda: 10.0}
robot: {radius: 0.0, wheelbase: 0.35, max_steering_deg: 35.0, max_speed: 1.0}
start: [1.5, 3.0, 0.0]
goal: [14.2, 9.0, 0.0]
obstacles:
  - [[0, 0], [16, 0], [16, 0.1], [0, 0.1]]
  - [[0, 9.9], [16, 9.9], [16, 10], [0, 10]]
  - [[0, 0], [0.1, 0], [0.1, 10], [0, 10]]
  - [[15.9, 0], [16, 0], [16, 10], [15.9, 10]]
  - [[0, 4.2], [3.8, 4.2], [3.8, 4.3], [0, 4.3]]
  - [[5, 4.2], [7.5, 4.2], [7.5, 4.3], [5, 4.3]]
  - [[8.9, 4.2], [11.2, 4.2], [11.2, 4.3], [8.9, 4.3]]
  - [[12.2, 4.2], [16, 4.2], [16, 4.3], [12.2, 4.3]]
  - [[0, 5.7], [1.5, 5.7], [1.5, 5.8], [0, 5.8]]
  - [[2.7, 5.7], [5, 5.7], [5, 5.8], [2.7, 5.8]]
  - [[6, 5.7], [9, 5.7], [9, 5.8], [6, 5.8]]
  - [[10.6, 5.7], [13.2, 5.7], [13.2, 5.8], [10.6, 5.8]]
  - [[14.4, 5.7], [16, 5.7], [16, 5.8], [14.4, 5.8]]
  - [[5.3, 0], [5.4, 0], [5.4, 4.25], [5.3, 4.25]]
  - [[10.6, 0], [10.7, 0], [10.7, 1], [10.6, 1]]
  - [[10.6, 2.2], [10.7, 2.2], [10.7, 4.25], [10.6, 4.25]]
  - [[4, 5.75], [4.1, 5.75], [4.1, 10], [4, 10]]
  - [[8, 5.75], [8.1, 5.75], [8.1, 10], [8, 10]]
  - [[12, 5.75], [12.1, 5.75], [12.1, 10], [12, 10]]
  - [[1, 1], [2.6, 1], [2.6, 1.8], [1, 1.8]]
  - [[6.5, 1.5], [8.5, 1.5], [8.5, 2.5], [6.5, 2.5]]
  - [[13, 7.4], [15, 7.4], [15, 8.2], [13, 8.2]]
  - [[0.5, 8.9], [3.5, 8.9], [3.5, 9.4], [0.5, 9.4]]
  - [[9.616, 8.172], [9.372, 8.416], [9.028, 8.416], [8.784, 8.172], [8.784, 7.828], [9.028, 7.584], [9.372, 7.584], [9.616, 7.828]]
  - [[14.6, 0.6], [15.4, 0.6], [15.4, 3.2], [14.6, 3.2]]

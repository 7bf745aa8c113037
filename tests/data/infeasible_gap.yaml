# infeasible_gap: a valid world with no safe path (for tests of the infeasible status).
# A 0.4 m wall across a 10 m x 5 m box with a single 0.3 m gap at y = 2.35-2.65: narrower than
# 2 x safety_margin = 0.4 m, so the free space eroded by the margin is cut in two and start and
# goal lie in different components. `hybridplan validate` accepts it; planning must report
# infeasible (exit 3), not crash.
# Units: metres, radians. Point Ackermann robot (L = 0.35 m, 35 deg), margin 0.2 m, lambda 10.
name: infeasible_gap
bounds: [0, 0, 10, 5]
safety_margin: 0.2
smoother: {lambda: 10.0}
robot: {radius: 0.0, wheelbase: 0.35, max_steering_deg: 35.0, max_speed: 1.0}
start: [1.0, 2.5, 0.0]
goal: [9.0, 2.5, 0.0]
obstacles:
  - [[4.8, 0], [5.2, 0], [5.2, 2.35], [4.8, 2.35]]
  - [[4.8, 2.65], [5.2, 2.65], [5.2, 5], [4.8, 5]]

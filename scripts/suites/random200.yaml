# 200 cases: 50 random obstacle fields x {pwb, pwl} x two safety margins, graph route,
# with time-parameterisation and pure-pursuit tracking.
# The worlds are generated with margin 0.2 m (start and goal keep 0.2 + 0.1 m from everything,
# start and goal connected at 0.2 m); the grid's margin then overrides safety_margin on the same
# obstacles, start and goal.
#   hybridplan sweep scripts/suites/random200.yaml --out out/sweep200
name: random200
worlds:
  - generator: random
    seeds: 0..49
    n_obstacles: 12
    margin: 0.2
methods: [pwb, pwl]
grid:
  route: graph
  track: true
  margin: [0.1, 0.2]

# A small suite: one bundled world and two generated ones, both QP methods, graph route.
#   hybridplan sweep docs/examples/small_suite.yaml --out out/small
name: small
worlds:
  - file: ../../worlds/sparse.yaml        # relative to this file
  - {generator: random, seeds: [3, 7]}
methods: [pwb, pwl]
grid:
  route: graph
  track: false

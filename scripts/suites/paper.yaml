# The paper's comparison (Results, Tables I and II): the four trajectory types on the two
# paper-like worlds, coarse route by graph search over the cells (deterministic), with tracking.
#   hybridplan sweep scripts/suites/paper.yaml --out out/sweep-paper
name: paper
worlds:
  - file: ../../worlds/sparse.yaml
  - file: ../../worlds/narrow_passage.yaml
methods: [pwl, pwl-nl, pwb, pwb-nl]
grid:
  route: graph
  track: true
  curvature_limit: false         # the paper's plain QP (the library now restricts curvature by default)

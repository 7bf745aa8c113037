"""Write the bundled example map: worlds/maps/warehouse.yaml + warehouse.pgm (map_server
format: shelves, grey unknown areas, specks), used by worlds/warehouse_map.yaml.

    python scripts/make_example_map.py [--out worlds/maps/warehouse.yaml]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hybridplan.world.mapgen import warehouse_image
from hybridplan.world.maps import write_map

ROWS, COLS, RESOLUTION = 350, 500, 0.06


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "worlds/maps/warehouse.yaml"))
    args = ap.parse_args()
    img = warehouse_image(ROWS, COLS, RESOLUTION, seed=1, specks=150)
    out = write_map(args.out, img, RESOLUTION)
    print(f"wrote {out} and {out.with_suffix('.pgm')} ({COLS} x {ROWS} pixels, {RESOLUTION} m)")


if __name__ == "__main__":
    main()

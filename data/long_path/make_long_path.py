#!/usr/bin/env python3
"""Writes the synthetic avalanche path of data/long_path (ESRI ASCII grids, UTM 32N metres).

The path falls 1,500 m over 3 km as z = 1500 (1 - s / 3000)^2 (45 deg at its top, level at its
foot), then runs level for 1.2 km; a U-shaped channel 60 m deep at 600 m from its axis; bumps of
3 m (wavelengths 170 m along, 130 m across) give the TIN facets and convex edges as a real DEM
has. The release is 10 m of rock debris over 200 m x 200 m at s = 200-400 m. Run from this
folder: python3 make_long_path.py (no dependency beyond Python's standard library);
--bump-height 1 --bump-wavelengths 400 300 --folder DIR writes the gentle variant of
docs/benchmarks.md, whose crests throw no flow off the ground below 190 m/s.
"""
import argparse
import math
import os

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--bump-height", type=float, default=3.0, help="amplitude of the bumps [m]")
parser.add_argument("--bump-wavelengths", type=float, nargs=2, default=[170.0, 130.0], metavar=("ALONG", "ACROSS"),
                    help="wavelengths of the bumps along and across the path [m]")
parser.add_argument("--folder", default=".", help="where to write the grids")
options = parser.parse_args()

CELL = 10.0                 # [m]
COLUMNS, ROWS = 420, 120    # 4.2 km along the path (east), 1.2 km across (north)
WEST, SOUTH = 400000.0, 5100000.0  # lower-left corner [m], UTM 32N


def height(s, y):
    """Ground elevation [m] at distance s [m] down the path and y [m] from its axis."""
    drop = 1500.0 * (1.0 - s / 3000.0) ** 2 if s < 3000.0 else 0.0
    channel = 60.0 * (y / 600.0) ** 2
    along, across = options.bump_wavelengths
    bumps = options.bump_height * math.sin(2.0 * math.pi * s / along) * math.cos(2.0 * math.pi * y / across)
    return drop + channel + bumps


def write(path, value):
    with open(path, "w") as out:
        out.write(f"ncols {COLUMNS}\nnrows {ROWS}\nxllcorner {WEST:.1f}\nyllcorner {SOUTH:.1f}\n")
        out.write(f"cellsize {CELL:.1f}\nNODATA_value -9999\n")
        for row in range(ROWS):  # north first
            y = (ROWS - row - 0.5) * CELL - 0.5 * ROWS * CELL
            out.write(" ".join(value((c + 0.5) * CELL, y) for c in range(COLUMNS)) + "\n")


write(os.path.join(options.folder, "path_dem.asc"), lambda s, y: f"{height(s, y):.2f}")
write(os.path.join(options.folder, "release_thickness.asc"), lambda s, y: "10" if 200.0 <= s <= 400.0 and abs(y) <= 100.0 else "-9999")

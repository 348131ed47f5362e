#!/usr/bin/env python3
"""Writes the LAMMPS data file of a peer-benchmark bed from its `x y radius` dump.

The repository keeps only the dumps (`bench/beds/bedN.xyr.gz`, the file our DEM reads); LAMMPS
reads a data file (`read_data` in `bench/lammps/in.bench2d`). Both codes then start from the
same numbers, the dump's ten significant digits.

    python3 scripts/bench-beds.py bench/beds/bed10k.xyr.gz bed10k.data

The data file holds atom style `sphere` rows `id type diameter density x y z 0 0 0`. LAMMPS
turns a row's density into a mass as density * 4/3 pi r^3 even in 2D, so the density written
is the disk's mass (areal density rho * thickness, times pi r^2) over 4/3 pi r^3: the law of
bench/README.md (2600 kg/m3, 1 m thick) gives 1950 / r. Velocities are not written: the timed
input sets them to zero.
"""

import argparse
import gzip
import math
import sys


def read_dump(path):
    """Returns ((xlo, xhi), (ylo, yhi), (zlo, zhi)) and the [(x, y, r)] rows of a text dump."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        lines = f.read().splitlines()
    try:
        i = lines.index("ITEM: NUMBER OF ATOMS")
        n = int(lines[i + 1])
        j = next(k for k, s in enumerate(lines) if s.startswith("ITEM: BOX BOUNDS"))
        box = [tuple(float(v) for v in lines[j + 1 + a].split()[:2]) for a in range(3)]
        k = next(k for k, s in enumerate(lines) if s.startswith("ITEM: ATOMS"))
    except (ValueError, StopIteration, IndexError) as e:
        sys.exit(f"{path}: not a LAMMPS text dump with NUMBER OF ATOMS, BOX BOUNDS, ATOMS ({e})")
    cols = lines[k].split()[2:]
    if cols[:3] != ["x", "y", "radius"]:
        sys.exit(f"{path}: ATOMS columns are {cols}, expected x y radius")
    rows = []
    for ln, s in enumerate(lines[k + 1 : k + 1 + n], start=k + 2):
        try:
            x, y, r = (float(v) for v in s.split()[:3])
        except ValueError:
            sys.exit(f"{path} line {ln}: '{s}' is not three numbers x y radius")
        if not r > 0.0:
            sys.exit(f"{path} line {ln}: radius {r} must be > 0")
        rows.append((x, y, r))
    if len(rows) != n:
        sys.exit(f"{path}: NUMBER OF ATOMS says {n}, the file holds {len(rows)} rows")
    return box, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dump", help="bed dump `x y radius` (.xyr or .xyr.gz)")
    ap.add_argument("out", help="LAMMPS data file to write")
    ap.add_argument("--density", type=float, default=2600.0, help="kg/m3 (default 2600)")
    ap.add_argument("--thickness", type=float, default=1.0, help="disk thickness, m (default 1)")
    a = ap.parse_args()
    if not (a.density > 0.0 and a.thickness > 0.0):
        sys.exit(f"--density {a.density} and --thickness {a.thickness} must both be > 0")
    box, rows = read_dump(a.dump)
    with open(a.out, "w") as f:
        f.write(f"LAMMPS data file written by scripts/bench-beds.py from {a.dump}\n\n")
        f.write(f"{len(rows)} atoms\n1 atom types\n\n")
        for (lo, hi), name in zip(box, ("x", "y", "z")):
            f.write(f"{lo!r} {hi!r} {name}lo {name}hi\n")
        f.write("\nAtoms # sphere\n\n")
        for i, (x, y, r) in enumerate(rows, start=1):
            mass = a.density * a.thickness * math.pi * r * r
            rho3 = mass / (4.0 / 3.0 * math.pi * r**3)
            f.write(f"{i} 1 {2.0 * r!r} {rho3!r} {x!r} {y!r} 0 0 0 0\n")


if __name__ == "__main__":
    main()

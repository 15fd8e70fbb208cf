#!/usr/bin/env python3
"""MoorPy's static equilibrium of a MoorDyn input file, printed as JSON.

    python moorpy_statics.py FILE

Used by tests/tests/integration/moorpy.rs as an independent static solution: MoorPy
(pip install moorpy==1.3.0) solves each line as a continuous elastic catenary with seabed
contact and finds the free points' equilibrium. Prints {"points": [{"r": [x, y, z],
"f": [fx, fy, fz]}...], "lines": [{"fA": [...], "fB": [...], "LBot": ...}...]}: each
point's position and the net force of its lines on it, and each line's force on its end A
and end B and its length lying on the seabed.
"""
import json
import sys

import moorpy


def main():
    system = moorpy.System(file=sys.argv[1])
    system.initialize()
    system.solveEquilibrium(tol=1e-9, maxIter=2000)
    out = {
        "points": [
            {"r": [float(v) for v in p.r], "f": [float(v) for v in p.getForces()]}
            for p in system.pointList
        ],
        "lines": [
            {
                "fA": [float(v) for v in line.fA],
                "fB": [float(v) for v in line.fB],
                "LBot": float(line.LBot),
            }
            for line in system.lineList
        ],
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()

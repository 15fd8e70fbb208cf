#!/usr/bin/env python3
"""A sweep of the fairlead's heave amplitude on the shipped seabed line
(scenes/mooring_seabed.toml: 500 m of chain, 50 links, its fairlead heaving at 0.6 rad/s):
the largest fairlead tension of each 60 s run against the amplitude, plotted.

    python python/examples/heave_sweep.py [--out docs/heave_sweep.png]

Needs the package (pip install ./python) and matplotlib.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import moorchain

REPO = Path(__file__).resolve().parents[2]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default=str(REPO / "docs" / "heave_sweep.png"))
    args = parser.parse_args()
    base = moorchain.Scene.from_toml(REPO / "scenes" / "mooring_seabed.toml")
    amplitudes = np.arange(0.5, 6.01, 0.5)
    largest, smallest = [], []
    for a in amplitudes:
        result = base.with_({"right.y": f"200 + {a}*sin(0.6*t)"}).run()
        # The fairlead is the right end: the magnitude of its pin force (H, V) at each row.
        tension = np.hypot(result.forces[:, -1, 0], result.forces[:, -1, 1])
        largest.append(tension.max() / 1e3)
        smallest.append(tension.min() / 1e3)
        print(f"heave {a:.1f} m: fairlead tension {tension.min() / 1e3:.1f} to {tension.max() / 1e3:.1f} kN")
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.plot(amplitudes, largest, "o-", label="largest")
    ax.plot(amplitudes, smallest, "s--", label="smallest")
    ax.set_xlabel("heave amplitude of the fairlead (m)")
    ax.set_ylabel("fairlead tension (kN)")
    ax.set_title("scenes/mooring_seabed.toml, 60 s at 0.6 rad/s")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

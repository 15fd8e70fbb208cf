#!/usr/bin/env python3
"""The Python package's cost against the `chain` command's, side by side in one run, and
the throughput of a batch of load cases. See bench/README.md.

    python3 bench/python_speed.py [--chain target/release/chain] [--rounds 21] [--cases 64]

Needs the package (pip install ./python), numpy and, for the Dask row, dask[distributed].

1. Example 1 (scenes/example1.toml, its 10 s): `chain run SCENE --out DIR` as a process,
   and `moorchain.Scene.from_toml(SCENE).run(out=DIR)` in this process (the same pipeline
   and files, plus reading them back into numpy arrays), alternated `--rounds` times;
   the medians and their ratio.
2. A batch of `--cases` cases of scenes/mooring_seabed.toml (60 s each) with the heave
   amplitude and period varied (a product of 8 amplitudes by `cases/8` periods):
   `chain batch --jobs 1`, `--jobs 2`, and `moorchain.batch.run` on a 2-worker Dask
   LocalCluster, each into a fresh folder; cases per second.
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--chain", default=str(REPO / "target" / "release" / "chain"))
    p.add_argument("--rounds", type=int, default=21)
    p.add_argument("--cases", type=int, default=64)
    p.add_argument("--no-dask", action="store_true")
    args = p.parse_args()
    import moorchain
    import moorchain.batch

    scene_path = REPO / "scenes" / "example1.toml"
    work = Path(tempfile.mkdtemp(prefix="moorchain-bench-"))
    try:
        cli, py = [], []
        scene = moorchain.Scene.from_toml(scene_path)
        for i in range(args.rounds):
            out = work / f"cli{i}"
            t0 = time.perf_counter()
            subprocess.run([args.chain, "run", str(scene_path), "--out", str(out)], check=True, capture_output=True)
            cli.append(time.perf_counter() - t0)
            out = work / f"py{i}"
            t0 = time.perf_counter()
            scene.run(out=out)
            py.append(time.perf_counter() - t0)
        c, q = statistics.median(cli), statistics.median(py)
        print(f"example 1, {args.rounds} rounds alternated: chain run {c * 1e3:.2f} ms, "
              f"Scene.run {q * 1e3:.2f} ms (median); Python / command = {q / c:.3f}")

        per = max(1, args.cases // 8)
        # A product of amplitude by angular frequency, written out case by case.
        lines = [f'base = "{REPO / "scenes" / "mooring_seabed.toml"}"']
        for a in (1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5):
            for k in range(per):
                w = round(0.4 + 0.05 * k, 3)
                lines += ["[[cases]]", f'name = "heave {a} m at {w} rad/s"', f'"right.y" = "200 + {a}*sin({w}*t)"']
        manifest = work / "sweep.toml"
        manifest.write_text("\n".join(lines) + "\n")
        n = 8 * per
        for jobs in (1, 2):
            out = work / f"batch{jobs}"
            t0 = time.perf_counter()
            subprocess.run([args.chain, "batch", str(manifest), "--out", str(out), "--jobs", str(jobs)], check=True, capture_output=True)
            dt = time.perf_counter() - t0
            print(f"chain batch --jobs {jobs}: {n} cases in {dt:.2f} s, {n / dt:.2f} cases/s")
        if not args.no_dask:
            from dask.distributed import Client, LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
                client.run(lambda: __import__("moorchain"))
                out = work / "dask"
                t0 = time.perf_counter()
                rows = moorchain.batch.run(manifest, out, client=client)
                dt = time.perf_counter() - t0
                assert all(r["status"] == "completed" for r in rows)
                print(f"moorchain.batch.run on a 2-worker LocalCluster: {n} cases in {dt:.2f} s, {n / dt:.2f} cases/s")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

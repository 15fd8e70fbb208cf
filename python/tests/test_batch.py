"""Batches from Python: serial and on a Dask LocalCluster, a worker killed mid-batch, a
resumed batch, bad manifests."""

import csv
import io
import os
import signal
import threading
import time
from pathlib import Path

import pytest

import moorchain.batch

REPO = Path(__file__).resolve().parents[2]
SEABED = REPO / "scenes" / "mooring_seabed.toml"


def manifest(tmp_path: Path, amplitudes, duration=20.0) -> Path:
    path = tmp_path / "manifest.toml"
    values = ", ".join(f'"200 + {a}*sin(0.6*t)"' for a in amplitudes)
    path.write_text(
        f'base = "{SEABED}"\nduration = {duration}\n[product]\n"right.y" = [{values}]\n"chain.links" = [50, 60]\n'
    )
    return path


def table(path: Path):
    """cases.csv's rows without their wall times (which differ from run to run)."""
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    for r in rows:
        r.pop("wall_time_s")
    return rows


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        with distributed.Client(c) as client:
            yield client


def test_a_dask_batch_is_the_serial_batch(tmp_path, cluster):
    m = manifest(tmp_path, [1, 2, 3])
    serial = moorchain.batch.run(m, tmp_path / "serial", jobs=1)
    dask = moorchain.batch.run(m, tmp_path / "dask", client=cluster)
    assert [r["status"] for r in serial] == ["completed"] * 6
    assert table(tmp_path / "serial" / "cases.csv") == table(tmp_path / "dask" / "cases.csv")
    for a, b in zip(serial, dask):
        a, b = dict(a), dict(b)
        a.pop("wall_time_s"), b.pop("wall_time_s")
        assert a == b
    assert serial[0]["right.y"] == "200 + 1*sin(0.6*t)" and serial[0]["chain.links"] == "50"
    assert serial[0]["fairlead_tension_max"] > serial[0]["fairlead_tension_min"] > 0


def test_a_killed_worker_loses_no_case(tmp_path, cluster):
    m = manifest(tmp_path, [1, 2, 3, 4], duration=60.0)
    moorchain.batch.run(m, tmp_path / "serial", jobs=2)
    out = tmp_path / "dask"
    done = {}
    worker = threading.Thread(target=lambda: done.setdefault("rows", moorchain.batch.run(m, out, client=cluster)))
    worker.start()
    # Kill a worker process once the batch is under way (a case finished or a minute).
    pids = cluster.run(os.getpid)
    deadline = time.time() + 60
    while time.time() < deadline and not list(out.glob("*/case.json")):
        time.sleep(0.01)
    finished_before = len(list(out.glob("*/case.json")))
    assert "rows" not in done and finished_before < 8, "the batch ended before a worker was killed"
    victim = sorted(pids.values())[0]
    os.kill(victim, signal.SIGKILL)
    worker.join(timeout=600)
    assert "rows" in done, "the batch did not finish"
    assert all(r["status"] == "completed" for r in done["rows"])
    assert table(tmp_path / "serial" / "cases.csv") == table(out / "cases.csv")


def test_a_resumed_batch_skips_what_was_done(tmp_path):
    m = manifest(tmp_path, [1])
    first = moorchain.batch.run(m, tmp_path / "run", jobs=1)
    forces = next((tmp_path / "run").glob("*/forces.csv"))
    stamp = forces.stat().st_mtime_ns
    again = moorchain.batch.run(m, tmp_path / "run", jobs=1)
    assert again == first  # the rows read back, wall times included
    assert forces.stat().st_mtime_ns == stamp


def test_bad_manifests_raise_with_their_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'base = "{SEABED}"\n[[cases]]\n"chain.links" = 1\n')
    with pytest.raises(ValueError, match=r"case 1 \(chain.links=1\): chain.links: must be at least 2, got 1"):
        moorchain.batch.run(bad, tmp_path / "out")
    bad.write_text(f'base = "{SEABED}"\n[product]\n"chain.links" = 3\n')
    with pytest.raises(ValueError, match="product.chain.links: must be a non-empty list"):
        moorchain.batch.cases(bad)
    with pytest.raises(ValueError, match="cannot read the manifest"):
        moorchain.batch.cases(tmp_path / "missing.toml")

"""The Python package against the ``chain`` command, the coupling API and the statics.

Run by ``python/run-tests`` (``cargo xtask test``), after the Rust tests have built the
command (``target/debug/chain``, or the binary named by ``CHAIN_BIN``).
"""

import math
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import moorchain

REPO = Path(__file__).resolve().parents[2]
SCENES = REPO / "scenes"
CHAIN = Path(os.environ.get("CHAIN_BIN", REPO / "target" / "debug" / "chain"))


def cli_run(scene: Path, out: Path, duration: float) -> None:
    subprocess.run(
        [str(CHAIN), "run", str(scene), "--out", str(out), "--duration", str(duration)],
        check=True,
        capture_output=True,
    )


def csv(path: Path) -> np.ndarray:
    # Rust's shortest round-trip formatting, read back exactly by float().
    rows = path.read_text().splitlines()[1:]
    return np.array([[float(v) for v in r.split(",")] for r in rows])


@pytest.mark.parametrize(
    "name,duration",
    [
        ("example1.toml", 10.0),
        ("mooring_seabed.toml", 6.0),
        ("example2_slack.toml", 1.0),
        ("example1_space.toml", 5.0),
    ],
)
def test_a_run_gives_the_commands_numbers_to_the_last_bit(tmp_path, name, duration):
    assert CHAIN.exists(), f"{CHAIN} is built by the Rust tests (cargo test --workspace)"
    cli_run(SCENES / name, tmp_path / "cli", duration)
    result = moorchain.Scene.from_toml(SCENES / name).run(duration=duration, out=tmp_path / "py")
    nodes = csv(tmp_path / "cli" / "nodes.csv")
    forces = csv(tmp_path / "cli" / "forces.csv")
    n = result.nodes.shape[1]
    # x, y per node in the plane; x, y, z in space (summary.json's "dimensions").
    d = result.summary.get("dimensions", 2)
    assert result.nodes.shape[2] == d == (3 if name.endswith("_space.toml") else 2)
    assert np.array_equal(result.t, nodes[:, 0])
    assert np.array_equal(result.nodes, nodes[:, 1:].reshape(-1, n, d))
    assert np.array_equal(result.forces, forces[:, 1:].reshape(-1, n, d))
    for key, file, skip in [("reactions", "reactions.csv", 1), ("tensions", "tensions.csv", 1), ("slack", "slack.csv", 2)]:
        path = tmp_path / "cli" / file
        if path.exists():
            assert np.array_equal(getattr(result, key), csv(path)[:, skip:]), key
        else:
            assert getattr(result, key) is None, key
    events = tmp_path / "cli" / "events.csv"
    if events.exists():
        rows = events.read_text().splitlines()[1:]
        assert len(result.events) == len(rows)
        for e, r in zip(result.events, rows):
            fields = r.split(",")
            assert e["kind"] == fields[1]
            assert e["t"] == float(fields[0])
            # The elastic peak (N) of an impact with an axial stiffness, else None.
            assert e["elastic_peak"] == (float(fields[10]) if fields[10] else None)
    assert result.summary["status"] == "completed"
    assert result.summary["subintervals"] > 0
    # The files written with out= are the command's.
    assert (tmp_path / "py" / "forces.csv").read_text() == (tmp_path / "cli" / "forces.csv").read_text()


def example1_motion(t):
    x = np.array([30 + 5 * math.cos(0.5 * t), 0.0, 20 + 3 * math.cos(1.25 * t)])
    v = np.array([-2.5 * math.sin(0.5 * t), 0.0, -3.75 * math.sin(1.25 * t)])
    a = np.array([-1.25 * math.cos(0.5 * t), 0.0, -4.6875 * math.cos(1.25 * t)])
    return x, v, a


def test_a_line_follows_the_scenes_run():
    """Example 1's fairlead coupled and driven with samples of its motion (quintic paths,
    accelerations given from the start) at a host step of 0.0125 s follows the run of the
    scene: 1e-8 of the largest force (both at tolerance 1e-10; the subintervals differ)."""
    scene = moorchain.Scene.from_toml(SCENES / "example1.toml").with_({"right.coupled": True})
    run = scene.run(duration=2.0)
    line = moorchain.Line(scene)
    assert line.coupled_points == 1
    # N = 10, M = 5 and the seed's effects: the generated kernel, as the run has.
    assert line.engine() == run.summary["solver"]["engine"] == "generated n10_m5_weight"
    dt = 0.0125
    x, v, a = example1_motion(0.0)
    line.init(x, v, a)
    scale = np.abs(run.forces).max()
    worst = 0.0
    t = 0.0
    for k in range(1, 161):
        x, v, a = example1_motion(k * dt)
        f = line.step(t, dt, x, v, a)
        t = k * dt
        if k % 8 == 0:
            row = k // 8  # the run's rows are every 0.1 s
            assert abs(run.t[row] - t) < 1e-12
            h, vv = run.forces[row, -1]
            worst = max(worst, abs(f[0] + h) / scale, abs(f[2] + vv) / scale)
            assert f[1] == 0.0
    assert worst < 1e-8, worst
    # The fairlead's node is where the host put it.
    assert np.allclose(line.positions()[-1], x, atol=1e-9)


def test_checkpoints_and_saved_states_continue_bitwise():
    line = moorchain.Line(moorchain.Scene.from_toml(SCENES / "example1.toml").with_({"right.coupled": True}))
    x, v, a = example1_motion(0.0)
    line.init(x, v, a)
    dt = 0.05
    for k in range(10):
        x, v, a = example1_motion((k + 1) * dt)
        line.step(k * dt, dt, x, v, a)
    saved = line.to_bytes()
    cp = line.checkpoint()
    later = []
    for k in range(10, 20):
        x, v, a = example1_motion((k + 1) * dt)
        later.append(line.step(k * dt, dt, x, v, a))
    line.restore(cp)
    again = [line.step(k * dt, dt, *example1_motion((k + 1) * dt)) for k in range(10, 20)]
    assert all(np.array_equal(p, q) for p, q in zip(later, again))
    fresh = moorchain.Line(moorchain.Scene.from_toml(SCENES / "example1.toml").with_({"right.coupled": True}))
    fresh.from_bytes(saved)
    third = [fresh.step(k * dt, dt, *example1_motion((k + 1) * dt)) for k in range(10, 20)]
    assert all(np.array_equal(p, q) for p, q in zip(later, third))
    with pytest.raises(RuntimeError, match="truncated|state"):
        fresh.from_bytes(saved[: len(saved) // 2])
    # A refused step leaves the line as it was: beyond reach.
    with pytest.raises(RuntimeError, match="beyond the chain's length"):
        fresh.step(20 * dt, dt, np.array([90.0, 0.0, 20.0]), np.zeros(3))


def test_the_catenary_matches_the_closed_forms():
    # Hanging: the vertical forces carry the weight, H is the same at both ends.
    L, W = 47.0, 50.0
    ha, va, hb, vb, info = moorchain.catenary(30.0, 20.0, L, W)
    assert hb == -ha and info["LBot"] == 0.0
    assert abs(-va - vb - W * L) < 1e-9 * W * L
    # The shape through both ends: with c = H/W, the chord reach sqrt(L^2 - ZF^2) is
    # 2 c sinh(XF / 2c).
    c = ha / W
    assert abs(2 * c * math.sinh(30.0 / (2 * c)) - math.sqrt(L * L - 400.0)) < 1e-9 * L
    # On the seabed: the scene's closed form (H 96.64 kN, V 237.75 kN, 202.81 m lying).
    ha, va, hb, vb, info = moorchain.catenary(400.0, 200.0, 500.0, 800.0, seabed=True)
    assert va == 0.0 and hb == -ha
    assert abs(-vb - 800.0 * (500.0 - info["LBot"])) < 1e-9 * 800.0 * 500.0
    assert abs(ha - 96643.4) < 0.1 and abs(info["LBot"] - 202.810) < 1e-3
    # The discrete statics approach it as N grows (second order).
    errors = []
    for n in (25, 50, 100, 200):
        h, v, hbn, vbn, inf = moorchain.catenary_links(400.0, 200.0, 500.0, 800.0, n, seabed=True)
        errors.append(abs(vbn - vb) / abs(vb))
        assert inf["nodes"].shape == (n + 1, 2)
    assert errors[-1] < 1e-4, errors


def moorpy_catenary(*args, **kwargs):
    catenary = pytest.importorskip("moorpy.Catenary").catenary
    return catenary(*args, **kwargs)


@pytest.mark.parametrize("xf,zf,length,weight,seabed", [(30.0, 20.0, 47.0, 50.0, False), (400.0, 200.0, 500.0, 800.0, True), (700.0, 200.0, 760.0, 1200.0, True)])
def test_the_catenary_matches_moorpys(xf, zf, length, weight, seabed):
    """MoorPy's catenary with EA = 1e16 N, nearly inextensible: the same forces to 1e-7 of
    the largest. (The difference is MoorPy's stretch and falls as 1/EA: on the taut third
    case 1.7e-6 at EA = 1e13 N, 1.7e-9 at 1e16 N.)"""
    ours = moorchain.catenary(xf, zf, length, weight, seabed=seabed)
    theirs = moorpy_catenary(xf, zf, length, 1e16, weight, CB=0 if seabed else -1000.0, Tol=1e-10)
    scale = max(abs(v) for v in theirs[:4])
    for a, b in zip(ours[:4], theirs[:4]):
        assert abs(a - b) <= 1e-7 * scale, (ours[:4], theirs[:4])
    assert abs(ours[4]["LBot"] - theirs[4]["LBot"]) <= 1e-7 * length


def test_bad_input_raises_with_the_commands_message(tmp_path):
    with pytest.raises(ValueError, match=r"chain.links: must be at least 2, got 1"):
        moorchain.Scene.from_toml(SCENES / "example1.toml").with_({"chain.links": 1})
    with pytest.raises(ValueError, match=r"chain.colour: unknown field `colour`"):
        moorchain.Scene.from_toml(SCENES / "example1.toml").with_(**{"chain.colour": "red"})
    with pytest.raises(ValueError, match=r"segments is an array|segments has"):
        moorchain.Scene.from_toml(SCENES / "mooring_segments.toml").with_({"segments.7.links": 3})
    with pytest.raises(ValueError, match="cannot read the scene"):
        moorchain.Scene.from_toml(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="line 8: line type chain: EI = 5"):
        bad = tmp_path / "bad.dat"
        text = (SCENES / "moordyn" / "mooring_seabed.dat").read_text()
        bad.write_text(text.replace("-1          0 ", "-1          5 "))
        moorchain.Scene.from_moordyn(bad)
    # A line from a scene without a coupled end.
    with pytest.raises(ValueError, match="no coupled end"):
        moorchain.Line(SCENES / "example1.toml")
    # A run that fails part-way: the ends pulled apart beyond the chain's length.
    scene = moorchain.Scene.from_toml(SCENES / "example1.toml").with_({"right.x": "35 + 10*t"})
    with pytest.raises(moorchain.RunError) as failed:
        scene.run(duration=5.0)
    r = failed.value.result
    assert not r.completed and r.summary["status"] == "failed"
    assert len(r.t) > 1 and r.t[-1] < 1.5
    assert r.nodes.shape[0] == len(r.t)


def test_from_moordyn_gives_the_imported_scene(tmp_path):
    scene = moorchain.Scene.from_moordyn(SCENES / "moordyn" / "mooring_seabed.dat", line=1)
    assert "coupled = true" in scene.text
    moving = scene.with_({"right.y": "2*sin(0.6*t)"})
    r = moving.run(duration=2.0)
    assert r.reactions is not None and r.reactions.shape[1] == 51
    line = moorchain.Line(SCENES / "moordyn" / "mooring_seabed.dat")
    line.init([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    f = line.step(0.0, 0.05, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    # At rest, the static force: the seabed line's 96.6 kN and 237.8 kN (N = 50).
    assert abs(f[0] + 96.6e3) < 0.5e3 and abs(f[2] + 237.8e3) < 0.5e3
    assert line.tensions().shape == (1, 4)


def test_a_run_releases_the_gil():
    """While a run computes in another thread, this thread's Python code goes on at a good
    share of its own pace (were the GIL held, this thread would stand still for the run,
    but for one switch interval of 5 ms)."""
    scene = moorchain.Scene.from_toml(SCENES / "mooring_seabed.toml")

    def count(until):
        ticks, start = 0, time.perf_counter()
        while not until():
            ticks += 1
        return ticks, time.perf_counter() - start

    alone, span = count(lambda t0=time.perf_counter(): time.perf_counter() - t0 > 0.1)
    baseline = alone / span
    running, finished = threading.Event(), threading.Event()

    def work():
        running.set()
        scene.run(duration=60.0)
        finished.set()

    worker = threading.Thread(target=work)
    worker.start()
    running.wait()
    ticks, elapsed = count(finished.is_set)
    worker.join()
    assert elapsed > 0.05, f"the run took only {elapsed} s: too short to tell"
    assert ticks / elapsed > 0.2 * baseline, (ticks, elapsed, baseline)

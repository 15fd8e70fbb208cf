#!/usr/bin/env python3
"""This solver and MoorDyn side by side at equal accuracy, each against its own converged answer.

Five lines, each built for both programs from the same data: MoorDyn's quasi-static chain
cases in 50, 200 and 600 m of water (the line data and options of its tests/Mooring
WD0050_Chain, WD0200_Chain and WD0600_Chain, heaved 2 m at a 10 s period), and the shipped
seabed line (scenes/mooring_seabed.toml) and hanging line (scenes/hanging_line.toml).
For each line and each way of driving it (host steps of 5, 25 and 100 ms through this
solver's C ABI and MoorDyn's Step, and free runs), and for each target (1 % and 0.1 %):
- each program's converged answer: this solver at 4 times the shipped links and tolerance
  1e-11 (a free run), MoorDyn at 4 times the file's segments, dtM a quarter of its
  stable step, stepped every dtM along the exact motion;
- the cheapest settings of each (this solver: links and tolerance; MoorDyn: segments and
  dtM) whose fairlead tension stays within the target of its own converged answer, the
  error being max |T - T_ref| / max |T_ref| over the run, sampled every 0.1 s;
- both at those settings, timed alternately in one loop: the ratio of their costs.
See bench/README.md ("Equal accuracy against MoorDyn") and docs/performance.md.

    python3 bench/moordyn_equal.py [--lib PATH] [--chain PATH] [--cases wd50,wd200,...]
                                   [--drives 0.005,0.025,0.1,free] [--targets 0.01,0.001]

Needs numpy and moordyn (pip install moordyn==2.7.2 numpy) and the release builds
(cargo build --release -p chain_cli -p chain_capi).
"""

import argparse
import ctypes
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

try:
    import numpy as np
except ImportError:
    sys.exit("numpy is not installed: pip install moordyn==2.7.2 numpy")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from moordyn_compare import CapturedOutput  # noqa: E402
from moordyn_step import Chain, load_lib  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = 0.1  # s: both programs' tensions are compared every 0.1 s (every drive hits it)
# Resolutions, as factors of the shipped links (segments). Each program's converged answer
# is at its case's "reference" factor times the shipped resolution, and the search looks
# at most at half of it, so that an error against the reference is within a factor of 2 of
# the true one even where the convergence is of first order (touchdowns on a seabed: see
# docs/performance.md).
FACTORS = [0.125, 0.1875, 0.25, 0.375, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0]
TOLERANCES = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9]
REFERENCE_TOLERANCE = 1e-10
# MoorDyn substeps per 0.1 s (dtM = 0.1 s / n): every host step of 5, 25 and 100 ms is a
# whole number of them where n is a multiple of 20; other n serve the free runs.
SUBSTEPS = [20, 40, 60, 80, 100, 120, 160, 200, 240, 320, 400, 480, 640, 800, 960, 1280,
            1600, 2000, 2560, 3200]


# ------------------------------------------------------------------------ the lines

def ramped_sine(amplitude, omega, ramp):
    """amplitude r(t) sin(omega t), r = 1 - exp(-(t/ramp)^2): position, velocity and
    acceleration (a start from rest: r, r' vanish at t = 0)."""
    def f(t):
        s, c = math.sin(omega * t), math.cos(omega * t)
        e = math.exp(-(t / ramp) ** 2)
        r, r1 = 1.0 - e, e * 2.0 * t / ramp ** 2
        r2 = e * (2.0 / ramp ** 2 - 4.0 * t * t / ramp ** 4)
        return (amplitude * r * s, amplitude * (r1 * s + omega * r * c),
                amplitude * (r2 * s + 2.0 * omega * r1 * c - omega * omega * r * s))
    expr = "%r*(1 - exp(-(t/%r)^2))*sin(%r*t)" % (amplitude, ramp, omega)
    return f, expr


def end_motion(x, y, x0=0.0, y0=0.0):
    """The moving end's ((x, y), velocity, acceleration) at t from the two coordinates'
    (value, rate, acceleration) functions, offset by (x0, y0)."""
    def f(t):
        (a, b) = (x(t), y(t))
        return (x0 + a[0], y0 + b[0]), (a[1], b[1]), (a[2], b[2])
    return f


def at_rest(t):
    return (0.0, 0.0, 0.0)


def links(base, factor):
    return [max(1, int(round(n * factor))) for n in base]


def moordyn_file(title, types, points, lines, options):
    """A MoorDyn v2 input file with the rows of its line types, points and lines, the
    case's own options, then those every case shares: dtM from CFL 0.1, g, the static
    solve of MoorDyn's quasi-static chain cases, no log and no output files."""
    rule = lambda name: ("-" * 23 + " " + name + " ").ljust(78, "-")  # noqa: E731
    return "\n".join([
        "--------------------- MoorDyn Input File ------------------------------------",
        title + " (written by bench/moordyn_equal.py)",
        rule("LINE TYPES"),
        "TypeName   Diam    Mass/m     EA     BA/-zeta    EI    Cd    Ca    CdAx    CaAx",
        "(name)     (m)     (kg/m)     (N)    (N-s/-)   (N-m^2) (-)   (-)   (-)     (-)",
        *types,
        rule("POINTS"),
        "ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca",
        "(#)  (-)         (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)",
        *points,
        rule("LINES"),
        "ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  Outputs",
        "(#)  (name)     (#)      (#)      (m)       (-)      (-)",
        *lines,
        rule("OPTIONS"),
        *options,
        "0.1       CFL", "9.81      g", "1.0       dtIC", "100.0     TmaxIC",
        "1.0e-4    threshIC", "0         writeLog", "1         disableOutput",
        "--------------------- need this line ----------------------------------------",
        "",
    ])


# MoorDyn's tests/Mooring quasi-static chain (facts read from its input files): 0.252 m
# chain of 390 kg/m, EA 1.674e9 N, critical internal damping, Cd 1.37, Ca 1, CdAx 0.64;
# water 1025 kg/m^3; seabed kBot 1e5, cBot 1e4, friction coefficient 0.5; static solve
# dtIC 1 s, TmaxIC 100 s, threshIC 1e-4; 10 m segments; the fairlead at (0, 0, 0).
CHAIN_DIAMETER = 0.252


def wd_case(depth, anchor_x, length, segments):
    heave, expr = ramped_sine(2.0, 2.0 * math.pi / 10.0, 5.0)
    displacement = math.pi / 4.0 * CHAIN_DIAMETER ** 2
    return {
        "title": "MoorDyn's WD%04d_Chain: %g m of chain, anchor %g m away in %g m of water, "
                 "heaved 2 m at 10 s" % (depth, length, anchor_x, depth),
        "duration": 20.0, "base": [segments], "moving": "right",
        "motion": end_motion(at_rest, heave),
        "scene": lambda n, extra: """[chain]
links = {n}
length = {length!r}
mass = 390.0
displacement = {disp!r}
diameter = {d!r}
gravity = 9.81

[left]
x = "{ax!r}"
y = "{ay!r}"

[right]
x = "0"
y = "{expr}"
{extra}
[water]
level = 0.0
density = 1025.0

[added_mass]
coefficient = 1.0

[drag]
normal = 1.37
tangential = 0.64

[seabed]
height = {ay!r}
""".format(n=n[0], length=length, disp=displacement, d=CHAIN_DIAMETER, ax=anchor_x,
           ay=-float(depth), expr=expr, extra=extra),
        "shift": 0.0,
        "moordyn": lambda n: (moordyn_file(
            "WD%04d chain, %d segments" % (depth, n[0]),
            ["chain  %r  390.0  1.674e9  -1  0.0  1.37  1.0  0.64  0.0" % CHAIN_DIAMETER],
            ["1  Fixed    %r  0.0  %r  0  0  0  0" % (anchor_x, -float(depth)),
             "2  Coupled  0.0  0.0  0.0  0  0  0  0"],
            ["1  chain  1  2  %r  %d  -" % (length, n[0])],
            ["%r  WtrDpth" % float(depth), "1025.0  rho", "1.0e5  kBot", "1.0e4  cBot",
             "0.5  FrictionCoefficient"]), {}),
        "fairlead_line": 1, "lines": 1,
        # touchdowns: both converge at first order (docs/performance.md)
        "reference": {"ours": 16.0, "moordyn": 8.0},
    }


def seabed_case():
    heave, expr = ramped_sine(2.0, 0.6, 5.0)
    return {
        "title": "scenes/mooring_seabed.toml: 500 m of chain at 800 N/m in air, anchor on the "
                 "seabed 200 m below, heaved 2 m at 0.6 rad/s (ramped from rest)",
        "duration": 30.0, "base": [50], "moving": "right",
        "motion": end_motion(at_rest, heave, 400.0, 200.0),
        "scene": lambda n, extra: """[chain]
links = {n}
length = 500.0
weight = 800.0
gravity = 9.81

[left]
x = "0"
y = "0"

[right]
x = "400"
y = "200 + {expr}"
{extra}
[seabed]
height = 0.0
""".format(n=n[0], expr=expr, extra=extra),
        # MoorDyn's z is the scene's y - 200: the fairlead at the surface, the bed at 200 m
        "shift": -200.0,
        "moordyn": lambda n: (moordyn_file(
            "scenes/moordyn/mooring_seabed.dat, %d segments" % n[0],
            ["chain  0.1  %r  1e9  -1  0  0  0  0  0" % (800.0 / 9.81)],
            ["1  Fixed    0.0    0.0  -200.0  0  0  0  0",
             "2  Coupled  400.0  0.0  0.0     0  0  0  0"],
            ["1  chain  1  2  500.0  %d  -" % n[0]],
            ["200.0  WtrDpth", "0.0  rho"]), {}),
        "fairlead_line": 1, "lines": 1,
        # touchdowns: both converge at first order (docs/performance.md)
        "reference": {"ours": 16.0, "moordyn": 8.0},
    }


# scenes/hanging_line.toml in MoorDyn: MoorDyn's one diameter carries both the buoyancy and
# the drag, so the diameter is the displacement's (sqrt(4 V / pi)) and the drag
# coefficients are scaled to keep Cd d (and CdAx pi d) the scene's. The scene gives no EA:
# MoorDyn's links take a studless chain's of that weight (45 mm, 1.75e8 N) and a fibre
# rope's (1e7 N). The top end's motion is the scene's, ramped up from rest as the others'
# (the scene starts it at 0.6 and 0.72 m/s: an elastic line takes that jump as an axial
# shock of sqrt(EA m) times it, several times its tension).
def hanging_case():
    sx, ex = ramped_sine(1.5, 0.4, 5.0)
    sy, ey = ramped_sine(0.8, 0.9, 5.0)
    d_chain, d_rope = math.sqrt(4 * 0.006 / math.pi), math.sqrt(4 * 0.004 / math.pi)
    cd_chain, cd_rope = 1.2 * 0.08 / d_chain, 1.2 * 0.06 / d_rope
    ct_chain, ct_rope = 0.4 * 0.08 / d_chain, 0.4 * 0.06 / d_rope
    return {
        "title": "scenes/hanging_line.toml: 60 m of chain and 40 m of rope below a clump, hanging "
                 "free in a 0.8 m/s current, the top end moving in x and y",
        "duration": 30.0, "base": [30, 20], "moving": "left",
        "motion": end_motion(sx, sy),
        "scene": lambda n, extra: """[[segments]]
links = {n0}
length = 60.0
weight = 400.0
displacement = 0.006
diameter = 0.08

[[segments]]
links = {n1}
length = 40.0
weight = 60.0
displacement = 0.004
diameter = 0.06

[chain]
gravity = 9.81

[[points]]
node = {clump}
mass = 800.0
volume = 0.1

[water]
level = 10.0
density = 1025.0

[drag]
normal = 1.2
tangential = 0.4

[current]
x = 0.8

[left]
x = "{ex}"
y = "{ey}"
{extra}
[right]
free = true
""".format(n0=n[0], n1=n[1], clump=n[0] + 1, ex=ex, ey=ey, extra=extra),
        "shift": -10.0,
        "moordyn": lambda n: (moordyn_file(
            "scenes/hanging_line.toml, %d + %d segments" % (n[0], n[1]),
            ["chain  %r  %r  1.75e8  -1  0  %r  0  %r  0" % (d_chain, 400.0 / 9.81, cd_chain, ct_chain),
             "rope   %r  %r  1e7     -1  0  %r  0  %r  0" % (d_rope, 60.0 / 9.81, cd_rope, ct_rope)],
            ["1  Coupled  0.0  0.0  -10.0   0      0    0  0",
             "2  Free     0.0  0.0  -70.0   800.0  0.1  0  0",
             "3  Free     0.0  0.0  -110.0  0      0    0  0"],
            ["1  chain  2  1  60.0  %d  -" % n[0], "2  rope  3  2  40.0  %d  -" % n[1]],
            ["1000.0  WtrDpth", "1025.0  rho", "1  Currents"]),
            {"current_profile.txt": "--- steady current (written by bench/moordyn_equal.py)\n"
                                    "uniform 0.8 m/s along x\nz ux uy uz\n"
                                    "-1000.0 0.8 0 0\n0.0 0.8 0 0\n"}),
        "fairlead_line": 1, "lines": 2,
        # no seabed: both converge at second order, and MoorDyn's dtM at 8 times the
        # segments (8 us) would take an hour
        "reference": {"ours": 8.0, "moordyn": 4.0},
    }


CASES = {
    "wd50": lambda: wd_case(50, 400.0, 410.0, 41),
    "wd200": lambda: wd_case(200, 700.0, 760.0, 76),
    "wd600": lambda: wd_case(600, 1500.0, 1700.0, 170),
    "seabed": seabed_case,
    "hanging": hanging_case,
}


# ---------------------------------------------------------------------- the runs

class Runs:
    """Every run of one line, cached by its settings: (program, drive, resolution, time
    setting) -> (tensions every 0.1 s or None if it blew up, seconds of stepping, calls)."""

    def __init__(self, case, lib, chain_exe, workdir):
        self.case, self.lib, self.chain_exe, self.workdir = case, lib, chain_exe, workdir
        self.cache = {}
        self.systems = {}
        self.log = os.path.join(workdir, "moordyn.log")
        self.samples = int(round(case["duration"] / SAMPLE))

    def ours(self, drive, factor, tol):
        key = ("ours", drive, factor, tol)
        if key not in self.cache:
            n = links(self.case["base"], factor)
            self.cache[key] = (self.ours_free(n, tol) if drive == "free"
                               else self.ours_coupled(n, tol, drive))
        return self.cache[key]

    def scene(self, n, tol, extra, name):
        path = os.path.join(self.workdir, name)
        with open(path, "w") as f:
            f.write("# written by bench/moordyn_equal.py\n")
            f.write(self.case["scene"](n, extra))
            f.write("\n[solver]\ntolerance = %r\n\n[output]\nduration = %r\ninterval = %r\n"
                    % (tol, self.case["duration"], SAMPLE))
        return path

    def ours_free(self, n, tol):
        """`chain run`: the moving end's force every 0.1 s (forces.csv), solve time from
        summary.json (the stepping alone, without the output's writing)."""
        path = self.scene(n, tol, "", "free.toml")
        out = os.path.join(self.workdir, "free_out")
        shutil.rmtree(out, ignore_errors=True)
        run = subprocess.run([self.chain_exe, "run", path, "--out", out], capture_output=True, text=True)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        if run.returncode != 0 or not summary.get("completed"):
            return None, 0.0, 0
        rows = np.loadtxt(os.path.join(out, "forces.csv"), delimiter=",", skiprows=1, ndmin=2)
        cols = (1, 2) if self.case["moving"] == "left" else (rows.shape[1] - 2, rows.shape[1] - 1)
        tension = np.hypot(rows[:, cols[0]], rows[:, cols[1]])
        return tension[: self.samples + 1], summary["solve_wall_time_s"], summary["subintervals"]

    def ours_coupled(self, n, tol, host):
        """The C ABI: chain_init at the motion's start, then chain_step with the moving end's
        position and velocity at each host step's end. Times the chain_step calls."""
        path = self.scene(n, tol, "coupled = true\n", "coupled.toml")
        motion = self.case["motion"]
        chain = Chain(self.lib, path)
        steps = int(round(self.case["duration"] / host))
        every = int(round(SAMPLE / host))
        tension = np.zeros(self.samples + 1)
        total = 0
        try:
            p0, v0, _ = motion(0.0)
            chain.init((p0[0], 0.0, p0[1]), (v0[0], 0.0, v0[1]))
            tension[0] = math.hypot(*chain.fairlead())
            step, perf = self.lib.chain_step, time.perf_counter_ns
            sysp, x, xd, f = chain.sys, chain.x, chain.xd, chain.f
            tp, dtp = ctypes.byref(chain.t), ctypes.byref(chain.dt)
            chain.dt.value = host
            for k in range(1, steps + 1):
                (px, py), (vx, vy), _ = motion(k * host)
                x[0], x[2], xd[0], xd[2] = px, py, vx, vy
                s = perf()
                code = step(sysp, x, xd, f, tp, dtp)
                total += perf() - s
                if code != 0:
                    return None, 0.0, 0
                if k % every == 0:
                    tension[k // every] = math.hypot(*chain.fairlead())
        finally:
            chain.close()
        return tension, total * 1e-9, steps

    def moordyn_system(self, factor):
        """MoorDyn's line at `factor` times the shipped segments after its static solve
        (dtM from CFL 0.1, as MoorDyn's quasi-static cases set it), and the state it left:
        every run at this resolution restarts from it (Deserialize, then SetDt), which
        gives the same numbers as a fresh Create and Init."""
        if factor not in self.systems:
            import moordyn
            text, extra = self.case["moordyn"](links(self.case["base"], factor))
            for name, body in extra.items():
                with open(os.path.join(self.workdir, name), "w") as f:
                    f.write(body)
            path = os.path.join(self.workdir, "md_%g.txt" % factor)
            with open(path, "w") as f:
                f.write(text)
            (px, py), _, _ = self.case["motion"](0.0)
            with CapturedOutput(self.log):
                system = moordyn.Create(path)
                # MoorDyn's static solve with the point at rest (with the motion's velocity
                # it does not converge); the first Step gives it its velocity
                if moordyn.Init(system, [px, 0.0, py + self.case["shift"]], [0.0, 0.0, 0.0]):
                    sys.exit("MoorDyn's Init failed on %s (see %s)" % (path, self.log))
            # moordyn.GetDt does not return its value (2.7.2): its C module's does
            import cmoordyn
            self.systems[factor] = (system, moordyn.Serialize(system), cmoordyn.get_dt(system))
        return self.systems[factor]

    def moordyn(self, drive, factor, substeps):
        """MoorDyn at dtM = 0.1 s / substeps: Step every host step (its position at the step's
        start, the velocity that reaches the next one), or every dtM for a free run along
        the exact motion. The fairlead tension from GetFASTtens; times the Step calls."""
        key = ("moordyn", drive, factor, substeps)
        if key in self.cache:
            return self.cache[key]
        import moordyn
        system, start, _ = self.moordyn_system(factor)
        dtm = SAMPLE / substeps
        host = dtm if drive == "free" else drive
        motion, shift = self.case["motion"], self.case["shift"]
        steps = int(round(self.case["duration"] / host))
        every = int(round(SAMPLE / host))
        tension = np.zeros(self.samples + 1)
        fl, nl = self.case["fairlead_line"] - 1, self.case["lines"]
        total = 0
        with CapturedOutput(self.log):
            moordyn.Deserialize(system, start)
            # 1e-9 larger: Step substeps min(dtM, what is left), so a host step takes exactly
            # its whole number of substeps instead of a rounding residue
            moordyn.SetDt(system, dtm * (1.0 + 1e-9))
            h, v, _, _ = moordyn.GetFASTtens(system, nl)
            tension[0] = math.hypot(h[fl], v[fl])
            step, perf = moordyn.Step, time.perf_counter_ns
            try:
                for k in range(steps):
                    (xa, ya), _, _ = motion(k * host)
                    (xb, yb), _, _ = motion((k + 1) * host)
                    s = perf()
                    step(system, [xa, 0.0, ya + shift], [(xb - xa) / host, 0.0, (yb - ya) / host],
                         k * host, host)
                    total += perf() - s
                    if (k + 1) % every == 0:
                        h, v, _, _ = moordyn.GetFASTtens(system, nl)
                        tension[(k + 1) // every] = math.hypot(h[fl], v[fl])
                        if not math.isfinite(tension[(k + 1) // every]):
                            break
            except Exception:  # MoorDyn raises on a NaN state: the run blew up
                tension[:] = np.nan
        blew_up = not (np.all(np.isfinite(tension)) and tension.max() < 100.0 * tension[0])
        self.cache[key] = (None if blew_up else tension, total * 1e-9, steps)
        return self.cache[key]

    def close(self):
        import moordyn
        with CapturedOutput(self.log):
            for system, _, _ in self.systems.values():
                moordyn.Close(system)
        self.systems = {}


def error(tension, reference):
    if tension is None:
        return None
    return float(np.max(np.abs(tension - reference)) / np.max(np.abs(reference)))
# -------------------------------------------------------------------- the search

def substeps_for(drive):
    """MoorDyn's dtM ladder (substeps per 0.1 s, coarse to fine) for a drive: a host step
    must be a whole number of dtM."""
    ladder = [1, 2, 4, 5, 8, 10, 16, 20] + SUBSTEPS[1:]
    if drive == "free":
        return ladder
    return [n for n in ladder if abs(n * drive / SAMPLE - round(n * drive / SAMPLE)) < 1e-9]


def cheapest(run, ladder, target, say, label, finest):
    """The cheapest (cost, factor, setting, error) of `run(factor, setting)` whose error is
    within `target`, or None; the smallest error seen (error, factor, setting); and the
    cost of the cheapest run that did not blow up at the finest resolution tried (a lower
    bound on the cost of reaching the target when it is not reached: a finer resolution
    costs more). For each resolution (coarse to fine, up to `finest`), the coarsest time
    setting that reaches the target. A resolution is left when refining in time twice in
    a row stops paying (the error falls by less than 30 %: its spatial error is reached);
    the search ends when a resolution costs twice the best."""
    best, closest, floor = None, None, None
    for factor in [f for f in FACTORS if f <= finest]:
        previous, found, stalls, floor_here = None, None, 0, None
        for setting in ladder:
            tension, seconds, _ = run(factor, setting)
            e = run.error(tension)
            if e is not None:
                floor_here = seconds if floor_here is None else min(floor_here, seconds)
            if e is not None and (closest is None or e < closest[0]):
                closest = (e, factor, setting)
            if e is not None and e <= target:
                found = (seconds, factor, setting, e)
                break
            if best is not None and seconds > 2.0 * best[0]:
                break
            if e is not None and previous is not None:
                stalls = stalls + 1 if e > 0.7 * previous else 0
                if stalls == 2:
                    break
            if e is not None:
                previous = e
        floor = floor_here if floor_here is not None else floor
        if found is not None:
            say("    %s: x%g, %s: error %.3g, %.4g s" % (label, factor, setting, found[3], found[0]))
            if best is None or found[0] < best[0]:
                best = found
            elif found[0] > 2.0 * best[0]:
                break
    if best is None and closest is not None:
        say("    %s: %g not reached; the smallest error, %.3g, at x%g, %s"
            % (label, target, closest[0], closest[1], closest[2]))
    return best, closest, floor


class Search:
    """A program's runs for one drive, with the error against its own converged answer."""

    def __init__(self, fn, reference):
        self.fn, self.reference = fn, reference

    def __call__(self, factor, setting):
        return self.fn(factor, setting)

    def error(self, tension):
        return error(tension, self.reference)


def call_overheads(lib, runs):
    """ns per call through Python of a call that does next to nothing: chain_get_fast_tens
    (six arguments through ctypes, as chain_step's, and a copy of four stored numbers), and
    moordyn.Step with dt = 0 (its lists in and out; MoorDyn then returns the coupled
    point's force without integrating). What each program's timed calls carry besides the
    stepping, at most."""
    import moordyn
    path = runs.scene(links(runs.case["base"], 1.0), 1e-6, "coupled = true\n", "overhead.toml")
    chain = Chain(lib, path)
    (px, py), _, _ = runs.case["motion"](0.0)
    chain.init((px, 0.0, py), (0.0, 0.0, 0.0))
    n = ctypes.c_int(1)
    h, v, ah, av = (ctypes.c_double(), ctypes.c_double(), ctypes.c_double(), ctypes.c_double())
    args = (chain.sys, ctypes.byref(n), ctypes.byref(h), ctypes.byref(v), ctypes.byref(ah),
            ctypes.byref(av))
    fn, reps = lib.chain_get_fast_tens, 100000
    s = time.perf_counter_ns()
    for _ in range(reps):
        fn(*args)
    ours = (time.perf_counter_ns() - s) / reps
    chain.close()
    system = runs.moordyn_system(1.0)[0]
    x, v = [px, 0.0, py + runs.case["shift"]], [0.0, 0.0, 0.0]
    call = moordyn.Step
    with CapturedOutput(runs.log):
        s = time.perf_counter_ns()
        for _ in range(reps // 10):
            call(system, x, v, 0.0, 0.0)
        theirs = (time.perf_counter_ns() - s) / (reps // 10)
    return ours, theirs


def timed_pair(runs, drive, ours, theirs, rounds):
    """Both programs at their chosen settings, alternately, `rounds` times: the fastest
    stepping time of each (the runs are deterministic; the minimum leaves out the
    machine's interruptions)."""
    a, b = [], []
    for r in range(rounds):
        order = [0, 1] if r % 2 == 0 else [1, 0]
        for which in order:
            if which == 0:
                runs.cache.pop(("ours", drive, ours[1], ours[2]), None)
                a.append(runs.ours(drive, ours[1], ours[2])[1])
            else:
                runs.cache.pop(("moordyn", drive, theirs[1], theirs[2]), None)
                b.append(runs.moordyn(drive, theirs[1], theirs[2])[1])
    return min(a), min(b)


def describe_ours(case, factor, tol):
    return "%s links, tol %g" % ("+".join(str(n) for n in links(case["base"], factor)), tol)


def describe_md(case, factor, substeps):
    return "%s segs, dtM %.3g ms" % ("+".join(str(n) for n in links(case["base"], factor)),
                                      1e3 * SAMPLE / substeps)


def run_case(name, args, lib, workdir, say):
    case = CASES[name]()
    os.makedirs(workdir, exist_ok=True)
    runs = Runs(case, lib, args.chain, workdir)
    say("=" * 100)
    say(case["title"] + " (%g s)" % case["duration"])
    ro, rm = case["reference"]["ours"], case["reference"]["moordyn"]
    ours_ref = runs.ours("free", ro, REFERENCE_TOLERANCE)[0]
    ours_half = runs.ours("free", ro / 2, REFERENCE_TOLERANCE)[0]
    if ours_ref is None or ours_half is None:
        sys.exit("this solver's reference run failed")
    _, _, dt_ref = runs.moordyn_system(rm)
    md_sub = next(n for n in SUBSTEPS if SAMPLE / n <= dt_ref)
    md_ref = runs.moordyn("free", rm, md_sub)[0]
    md_half = runs.moordyn("free", rm / 2, md_sub)[0]
    if md_ref is None or md_half is None:
        sys.exit("MoorDyn's reference run blew up")
    say("  converged answers: this solver %s (free run), max T %.6g N, changes by %.2g from half the "
        "links; MoorDyn %s (every dtM), max T %.6g N, changes by %.2g from half the segments; "
        "they differ by %.2g" % (describe_ours(case, ro, REFERENCE_TOLERANCE),
                                 ours_ref.max(), error(ours_half, ours_ref),
                                 describe_md(case, rm, md_sub), md_ref.max(),
                                 error(md_half, md_ref), error(md_ref, ours_ref)))
    ours_call, md_call = call_overheads(lib, runs)
    rows = []
    for drive in args.drives:
        for target in args.targets:
            say("  drive %s, target %g:" % (drive, target))
            o, o_close, _ = cheapest(Search(lambda f, s: runs.ours(drive, f, s), ours_ref),
                                     TOLERANCES, target, say, "this solver",
                                     case["reference"]["ours"] / 2)
            m, m_close, m_floor = cheapest(Search(lambda f, s: runs.moordyn(drive, f, s), md_ref),
                                           substeps_for(drive), target, say, "MoorDyn",
                                           case["reference"]["moordyn"] / 2)
            if o is None or m is None:
                # MoorDyn not reached: its cost exceeds that of its finest resolution tried
                bound = None
                if o is not None and m_floor is not None:
                    bound = m_floor / runs.ours(drive, o[1], o[2])[1]
                rows.append((drive, target, o or o_close, m or m_close, None, bound, 0, 0))
                continue
            to, tm = timed_pair(runs, drive, o, m, args.rounds)
            calls_o = 0 if drive == "free" else runs.ours(drive, o[1], o[2])[2]
            calls_m = runs.moordyn(drive, m[1], m[2])[2]
            rows.append((drive, target, o, m, to, tm, calls_o, calls_m))
            say("    -> this solver %s: %.4g ms, error %.3g; MoorDyn %s: %.4g ms, error %.3g; "
                "MoorDyn / this solver %.1f" % (describe_ours(case, o[1], o[2]), 1e3 * to, o[3],
                                                describe_md(case, m[1], m[2]), 1e3 * tm, m[3], tm / to))
    runs.close()
    return {"name": name, "case": case, "rows": rows, "overheads": (ours_call, md_call)}


def table(results, targets, say):
    """One Markdown table per target: each line and drive, both programs' cheapest settings
    reaching it, their costs (ms of stepping for the whole run) and errors, the ratio, and
    the ratio with each timed call's Python cost taken off."""
    for target in targets:
        say()
        say("Target %g:" % target)
        say()
        say("| line | drive | this solver: settings | ms | error | MoorDyn: settings | ms | error "
            "| MoorDyn / this solver | without Python's calls |")
        say("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for r in results:
            rows = [row for row in r["rows"] if row[1] == target]
            for drive, _, o, m, to, tm, calls_o, calls_m in rows:
                say(table_row(r, drive, o, m, to, tm, calls_o, calls_m))
    for r in results:
        say("%s: from Python, a chain_get_fast_tens call costs %.2f us, a moordyn.Step of "
            "dt = 0 %.2f us: 'without Python's calls' takes that off each timed call"
            % (r["name"], r["overheads"][0] * 1e-3, r["overheads"][1] * 1e-3))


def table_row(r, drive, o, m, to, tm, calls_o, calls_m):
    """A table's row. o, m: the cheapest settings reaching the target (cost, factor,
    setting, error), or the closest to it (error, factor, setting); to, tm: the timed
    costs, or (to None) a lower bound on the ratio in tm."""
    case = r["case"]
    oc, mc = r["overheads"]
    label = "free run" if drive == "free" else "%g ms host steps" % (1e3 * drive)
    if to is None:
        def cell(x, describe):
            if x is None:
                return "none ran | | |"
            if len(x) == 4:
                return "%s | | %.2g |" % (describe(case, x[1], x[2]), x[3])
            return "not reached (closest: %s) | | %.2g |" % (describe(case, x[1], x[2]), x[0])
        return "| %s | %s | %s %s %s | |" % (r["name"], label, cell(o, describe_ours),
                                           cell(m, describe_md),
                                           "" if tm is None else "> %.0f" % tm)
    net_o = max(to - calls_o * oc * 1e-9, 1e-9)
    net_m = max(tm - calls_m * mc * 1e-9, 1e-9)
    return "| %s | %s | %s | %.3g | %.2g | %s | %.3g | %.2g | %.1f | %.1f |" % (
        r["name"], label, describe_ours(case, o[1], o[2]), 1e3 * to, o[3],
        describe_md(case, m[1], m[2]), 1e3 * tm, m[3], tm / to, net_m / net_o)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lib", default=os.path.join(REPO, "target", "release", "libchain_capi.so"))
    ap.add_argument("--chain", default=os.path.join(REPO, "target", "release", "chain"))
    ap.add_argument("--cases", default=",".join(CASES), help="default: %(default)s")
    ap.add_argument("--drives", default="0.005,0.025,0.1,free",
                    help="host steps (s) and/or free (default %(default)s)")
    ap.add_argument("--targets", default="0.01,0.001", help="default %(default)s")
    ap.add_argument("--rounds", type=int, default=3, help="timed rounds side by side (default 3)")
    ap.add_argument("--workdir", help="keep the scenes, MoorDyn inputs and logs here")
    args = ap.parse_args()
    args.drives = [d if d == "free" else float(d) for d in args.drives.split(",")]
    args.targets = [float(t) for t in args.targets.split(",")]
    try:
        import moordyn  # noqa: F401
        from importlib.metadata import version
        md_version = version("moordyn")
    except ImportError:
        sys.exit("moordyn is not installed: pip install moordyn==2.7.2 numpy")
    for path, build in ((args.lib, "chain_capi"), (args.chain, "chain_cli")):
        if not os.path.isfile(path):
            sys.exit("%s not found: cargo build --release -p %s" % (path, build))
    lib = load_lib(args.lib)
    workdir = args.workdir or tempfile.mkdtemp(prefix="moordyn_equal_")
    say = lambda s="": print(s, flush=True)  # noqa: E731
    say("moordyn %s, numpy %s, Python %s" % (md_version, np.__version__, sys.version.split()[0]))
    try:
        results = []
        for name in [c.strip() for c in args.cases.split(",") if c.strip()]:
            if name not in CASES:
                sys.exit("unknown case %r (%s)" % (name, ", ".join(CASES)))
            results.append(run_case(name, args, lib, os.path.join(workdir, name), say))
        say()
        table(results, args.targets, say)
    finally:
        if not args.workdir:
            shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()

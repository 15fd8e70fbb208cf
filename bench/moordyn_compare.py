#!/usr/bin/env python3
"""Example 1 with MoorDyn (lumped mass) and with this solver (rigid links).

Both are compared with a continuous-cable estimate: this solver's right-end
force at N = 20 ... 640 links, Richardson-extrapolated in N. See bench/README.md.

    python3 bench/moordyn_compare.py [--quick] [--chain PATH]

Needs numpy and moordyn (pip install moordyn==2.7.2 numpy).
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

# Example 1 (scenes/example1.toml).
LENGTH = 47.0  # m
WEIGHT = 50.0  # N/m
GRAVITY = 9.81  # m/s^2
MASS = WEIGHT / GRAVITY  # kg/m
DURATION = 10.0  # s
INTERVAL = 0.1  # s
ROWS = int(round(DURATION / INTERVAL)) + 1  # t = 0, 0.1, ..., 10
LATE = 2.0  # s: start of the window after MoorDyn's start-up ringing

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_CHAINS = [os.path.join(REPO, "target", "release", "chain")]

SCENE = """[chain]
links = {links}
length = {length!r}
weight = {weight!r}
gravity = {gravity!r}
[left]
x = "0"
y = "0"
[right]
x = "30 + 5*cos(0.5*t)"
y = "20 + 3*cos(1.25*t)"
[initial]
shape = "catenary"
[solver]
{solver}
[output]
duration = {duration!r}
interval = {interval!r}
"""


def right_end(t):
    """Prescribed right end: position, velocity, acceleration (x, y)."""
    c1, s1 = math.cos(0.5 * t), math.sin(0.5 * t)
    c2, s2 = math.cos(1.25 * t), math.sin(1.25 * t)
    pos = (30.0 + 5.0 * c1, 20.0 + 3.0 * c2)
    vel = (-2.5 * s1, -3.75 * s2)
    acc = (-1.25 * c1, -4.6875 * c2)
    return pos, vel, acc


def static_catenary_force():
    """Right-end force (H, V) of the continuous inextensible catenary at t = 0."""
    (xr, yr), _, _ = right_end(0.0)
    chord = math.sqrt(LENGTH ** 2 - yr ** 2)
    # 2 c sinh(xr / 2c) = sqrt(L^2 - h^2), decreasing in c: bisection
    lo, hi = 1e-3, 1e4
    for _ in range(200):
        c = 0.5 * (lo + hi)
        if 2.0 * c * math.sinh(min(xr / (2.0 * c), 700.0)) > chord:
            lo = c
        else:
            hi = c
    x0 = 0.5 * xr - c * math.atanh(yr / LENGTH)  # abscissa of the lowest point
    return WEIGHT * c, WEIGHT * c * math.sinh((xr - x0) / c)


# ---------------------------------------------------------------- this solver

def run_chain(binary, workdir, links, solver):
    """Run `chain run` on example 1 with N links; return forces and timings."""
    name = "chain_n%d_%s" % (links, "fixed" if "step" in solver else "tol")
    scene = os.path.join(workdir, name + ".toml")
    out = os.path.join(workdir, name)
    with open(scene, "w") as f:
        f.write(SCENE.format(links=links, length=LENGTH, weight=WEIGHT, gravity=GRAVITY,
                             solver=solver, duration=DURATION, interval=INTERVAL))
    t0 = time.perf_counter()
    proc = subprocess.run([binary, "run", scene, "--out", out],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process_s = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit("chain failed for N = %d:\n%s" % (links, proc.stderr))
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    if summary.get("status") != "completed":
        sys.exit("chain run for N = %d did not complete: %s" % (links, summary.get("error")))
    data = np.genfromtxt(os.path.join(out, "forces.csv"), delimiter=",", names=True)
    if len(data) != ROWS:
        sys.exit("chain run for N = %d wrote %d rows, expected %d" % (links, len(data), ROWS))
    static = summary.get("initial", {}).get("static_pin_forces_n", {})
    return {
        "links": links,
        "t": np.asarray(data["t"]),
        "H": np.asarray(data["H%d" % (links + 1)]),
        "V": np.asarray(data["V%d" % (links + 1)]),
        "solve_s": summary["solve_wall_time_s"],
        "run_s": summary["run_wall_time_s"],
        "process_s": process_s,
        "steps": summary["steps"]["accepted"],
        "static": (static.get("H"), static.get("V_last")),
    }


# ------------------------------------------------------------ reference in N

def vec_diff(a, b, rows):
    return np.hypot(a["H"][rows] - b["H"][rows], a["V"][rows] - b["V"][rows])


def observed_order(f1, f2, f3, rows, norm):
    """p from three runs at N, 2N, 4N over the given rows."""
    d12 = norm(vec_diff(f2, f1, rows))
    d23 = norm(vec_diff(f3, f2, rows))
    return math.log2(d12 / d23) if d23 > 0 and d12 > 0 else float("nan")


def extrapolate(f2, f3, p):
    """Richardson: F_inf = F_N + (F_N - F_{N/2}) / (2^p - 1), per row and component."""
    k = 1.0 / (2.0 ** p - 1.0)
    return {"H": f3["H"] + k * (f3["H"] - f2["H"]), "V": f3["V"] + k * (f3["V"] - f2["V"])}


def max_norm(x):
    return float(np.max(np.abs(x)))


def rms_norm(x):
    return float(np.sqrt(np.mean(np.square(x))))


# --------------------------------------------------------------------- MoorDyn

MOORDYN_INPUT = """--------------------- MoorDyn Input File ------------------------------------
Example 1 chain: no water (rho = 0), no drag, no added mass
----------------------- LINE TYPES ------------------------------------------
TypeName   Diam    Mass/m     EA         BA/-zeta    EI         Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)    (-)    (-)    (-)     (-)
chain      {diam!r}   {mass!r}   {ea!r}   {ba!r}   0.0   0.0   0.0   0.0   0.0
----------------------- POINTS ----------------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)  (-)         (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1    Fixed       0.0     0.0   0.0    0      0       0      0
2    Coupled     {x0!r}  0.0   {z0!r}   0      0       0      0
----------------------- LINES -----------------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  Outputs
(#)  (name)     (#)      (#)      (m)       (-)      (-)
1    chain      1        2        {length!r}   {segments}   -
----------------------- OPTIONS ---------------------------------------------
{dtm!r}   dtM         - time step of the mooring integration (s)
rk2       tScheme     - MoorDyn's default scheme
{gravity!r}   g
{depth!r}   WtrDpth     - seabed far below the chain
0.0       rho         - no water
0         writeLog
--------------------- need this line ----------------------------------------
"""


class CapturedOutput:
    """Send the C library's stdout and stderr to a log file while active."""

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self.log = open(self.path, "a")
        self.saved = (os.dup(1), os.dup(2))
        os.dup2(self.log.fileno(), 1)
        os.dup2(self.log.fileno(), 2)
        return self

    def __exit__(self, *exc):
        try:
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):
            pass
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(self.saved[0], 1)
        os.dup2(self.saved[1], 2)
        os.close(self.saved[0])
        os.close(self.saved[1])
        self.log.close()
        return False


ABSURD_N = 1e5  # a force above this (40 times the largest in the scene) is a blow-up


def run_moordyn(workdir, segments, dtm, ea, ba, couple=None, hold=False, tag=""):
    """Example 1 in MoorDyn with the right end coupled every `couple` seconds.

    Returns the forces at the output rows as the support's push on the chain
    (this solver's sign convention): `step` from what Step returns (the net force
    on the fairlead node, its weight included, its inertia not), `support` with
    the node's inertia m a taken into account. With `hold` the fairlead stays at
    its initial position (for timing MoorDyn's own steps alone).
    """
    import moordyn

    couple = dtm if couple is None else couple
    per_row = int(round(INTERVAL / couple))
    if abs(per_row * couple - INTERVAL) > 1e-12 * INTERVAL:
        raise ValueError("the coupling step must divide the output interval")
    (x0, z0), _, _ = right_end(0.0)
    name = "md_n%d_dt%.3e%s" % (segments, dtm, tag)
    path = os.path.join(workdir, name + ".txt")
    with open(path, "w") as f:
        f.write(MOORDYN_INPUT.format(diam=0.05, mass=MASS, ea=ea, ba=ba, x0=x0, z0=z0,
                                     length=LENGTH, segments=segments, dtm=dtm,
                                     gravity=GRAVITY, depth=1000.0))
    res = {"segments": segments, "dtm": dtm, "ok": False, "rows": 0, "init_s": float("nan"),
           "loop_s": float("nan"), "reason": ""}
    step_f = np.full((ROWS, 2), np.nan)
    support_f = np.full((ROWS, 2), np.nan)
    with CapturedOutput(os.path.join(workdir, name + ".log")):
        system = moordyn.Create(path)
        try:
            t0 = time.perf_counter()
            err = moordyn.Init(system, [x0, 0.0, z0], [0.0, 0.0, 0.0])
            res["init_s"] = time.perf_counter() - t0
            if err:
                raise RuntimeError("Init returned %d" % err)
            line = moordyn.GetLine(system, 1)
            # static support force after the initial-condition solve: the last segment's
            # tension (a vector from node N-1 to node N) minus the end node's weight
            ten = moordyn.GetLineNodeTen(line, segments)
            wgt = moordyn.GetLineNodeWeight(line, segments)
            res["static"] = (ten[0] - wgt[0], ten[2] - wgt[2])
            node_mass = MASS * LENGTH / segments / 2.0
            steps = (ROWS - 1) * per_row
            t0 = time.perf_counter()
            for k in range(steps):
                t = k * couple
                (xa, za), _, _ = right_end(0.0 if hold else t)
                (xb, zb), _, _ = right_end(0.0 if hold else t + couple)
                # start position and the chord's velocity: a continuous piecewise-linear path
                v = [(xb - xa) / couple, 0.0, (zb - za) / couple]
                f = moordyn.Step(system, [xa, 0.0, za], v, t, couple)
                if k == 0:
                    node_mass = moordyn.GetLineNodeM(line, segments)[0][0]
                if (k + 1) % per_row == 0:
                    row = (k + 1) // per_row
                    fx, fz = f[0], f[2]
                    if not (math.isfinite(fx) and math.isfinite(fz)) or math.hypot(fx, fz) > ABSURD_N:
                        res["reason"] = "blew up at t = %.1f s" % (row * INTERVAL)
                        break
                    _, _, (ax, az) = right_end(row * INTERVAL)
                    # the chain pulls the support with (fx, fz) - m a; report the support's push
                    step_f[row] = (-fx, -fz)
                    support_f[row] = (-(fx - node_mass * ax), -(fz - node_mass * az))
                    res["rows"] = row
            else:
                res["ok"] = True
            res["loop_s"] = time.perf_counter() - t0
            res["node_mass"] = node_mass
        except RuntimeError as e:
            res["reason"] = "error: %s" % e
        finally:
            moordyn.Close(system)
    with open(os.path.join(workdir, name + ".log")) as f:
        for text in f:
            if text.startswith("Remaining error after"):
                res["ic_residual"] = text.strip()
    res["step"] = {"H": step_f[:, 0], "V": step_f[:, 1]}
    res["support"] = {"H": support_f[:, 0], "V": support_f[:, 1]}
    return res


def search_dtm(workdir, segments, ea, ba, agree, start=1e-3, tries=7, log=print):
    """Largest dtM = start / 2^k that runs the 10 s and agrees with dtM / 2.

    Agreement: the largest difference in |F| over the rows (support force)
    below `agree` times the largest |F|. Returns (accepted run, half-step run,
    largest dtM that ran without blowing up).
    """
    prev = None
    largest_stable = None
    for k in range(tries):
        dtm = start / 2 ** k
        r = run_moordyn(workdir, segments, dtm, ea, ba)
        if not r["ok"]:
            log("    dtM = %.4g s: unstable (%s)" % (dtm, r["reason"]))
            prev = None
            continue
        if largest_stable is None:
            largest_stable = dtm
        if prev is not None:
            a = magnitude(prev["support"])[1:]
            b = magnitude(r["support"])[1:]
            diff = float(np.max(np.abs(a - b)))
            rel = diff / float(np.max(np.abs(b)))
            log("    dtM = %.4g s: ran; against dtM/2: max ||F| difference| %.3g N (%.2g of max |F|)"
                % (prev["dtm"], diff, rel))
            if rel < agree:
                return prev, r, largest_stable
        prev = r
    sys.exit("no dtM down to %.3g s gave a converged MoorDyn run for %d segments"
             % (start / 2 ** (tries - 1), segments))


def magnitude(f):
    return np.hypot(f["H"], f["V"])


# ----------------------------------------------------------------------- main

def find_chain(arg):
    if arg:
        return arg
    for p in DEFAULT_CHAINS:
        if os.path.isfile(p) and os.access(p, os.X_OK):
            return p
    sys.exit("no chain binary found; build it with `cargo build --release -p chain_cli` "
             "and pass --chain target/release/chain")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chain", help="chain binary (default: %s, else %s)" % tuple(DEFAULT_CHAINS))
    ap.add_argument("--quick", action="store_true", help="skip N = 640 in the reference")
    ap.add_argument("--segments", default="10,40", help="MoorDyn segment counts (default 10,40)")
    ap.add_argument("--ea", type=float, default=1e8, help="MoorDyn axial stiffness EA, N (default 1e8)")
    ap.add_argument("--ba", type=float, default=-1.0,
                    help="MoorDyn internal damping: N s, or minus the fraction of critical (default -1)")
    ap.add_argument("--dtm", type=float,
                    help="fixed MoorDyn dtM (s, dividing 0.1 s) instead of the search")
    ap.add_argument("--agree", type=float, default=0.01,
                    help="dtM search: allowed max ||F(dtM)| - |F(dtM/2)|| relative to max |F| (default 0.01)")
    ap.add_argument("--workdir", help="keep the scenes, MoorDyn inputs and logs here")
    args = ap.parse_args()

    try:
        import moordyn  # noqa: F401
        from importlib.metadata import version
        md_version = version("moordyn")
    except ImportError:
        sys.exit("moordyn is not installed: pip install moordyn==2.7.2 numpy")

    chain = find_chain(args.chain)
    segments = [int(s) for s in args.segments.split(",") if s.strip()]
    workdir = args.workdir or tempfile.mkdtemp(prefix="moordyn_compare_")
    os.makedirs(workdir, exist_ok=True)
    say = lambda s="": print(s, flush=True)  # noqa: E731

    say("Example 1: L = %g m, w = %g N/m, g = %g m/s^2, %g s, rows every %g s" %
        (LENGTH, WEIGHT, GRAVITY, DURATION, INTERVAL))
    say("chain binary: %s" % chain)
    say("moordyn %s, numpy %s, Python %s" % (md_version, np.__version__, sys.version.split()[0]))
    say()

    # This solver: the references and the table's own rows.
    ref_links = [20, 40, 80, 160, 320] + ([] if args.quick else [640])
    say("This solver, tolerance 1e-10, N = %s ..." % ", ".join(str(n) for n in ref_links))
    runs = {}
    for n in ref_links:
        runs[n] = run_chain(chain, workdir, n, "tolerance = 1e-10")
        say("  N = %4d: %5d steps, solve %.3f s" % (n, runs[n]["steps"], runs[n]["solve_s"]))
    seed = run_chain(chain, workdir, 10, "terms = 5\nstep = 0.0125")
    tol10 = run_chain(chain, workdir, 10, "tolerance = 1e-10")
    t = runs[ref_links[0]]["t"]
    all_rows = np.arange(ROWS)
    cmp_rows = np.arange(1, ROWS)  # t = 0 excluded, see README
    late_rows = np.nonzero(t >= LATE - 1e-9)[0]
    early_half = np.nonzero(t <= 5.0 + 1e-9)[0]
    late_half = np.nonzero(t >= 5.0 - 1e-9)[0]

    # Continuous-cable estimate from the last three N.
    n1, n2, n3 = ref_links[-3:]
    f1, f2, f3 = runs[n1], runs[n2], runs[n3]
    p = observed_order(f1, f2, f3, all_rows, max_norm)
    say()
    say("Continuous-cable estimate from N = %d, %d, %d" % (n1, n2, n3))
    say("  differences between successive N (vector |F_2N - F_N| over all rows):")
    for a, b in zip(ref_links, ref_links[1:]):
        d = vec_diff(runs[b], runs[a], all_rows)
        say("    %4d -> %4d: max %.4f N, RMS %.4f N (largest at t = %.1f s)"
            % (a, b, d.max(), rms_norm(d), t[int(np.argmax(d))]))
    say("  observed order p (max norm, all rows) = %.3f" % p)
    for label, rows in (("max norm, 0-5 s", early_half), ("max norm, 5-10 s", late_half)):
        say("    for comparison: p (%s) = %.3f" % (label, observed_order(f1, f2, f3, rows, max_norm)))
    say("    for comparison: p (RMS norm, all rows) = %.3f"
        % observed_order(f1, f2, f3, all_rows, rms_norm))
    p_used = p
    if not (0.5 <= p <= 4.0):
        p_used = min(max(p, 0.5), 4.0) if math.isfinite(p) else 1.0
        say("  p outside [0.5, 4]: not in the asymptotic range; extrapolating with p = %.2f" % p_used)
    ref = extrapolate(f2, f3, p_used)
    ref_mag = magnitude(ref)
    remaining = np.abs(ref_mag - magnitude(f3))
    say("  estimated remaining error |F_inf - F_%d|: max %.3f N (t >= %g s: %.3f N), RMS %.3f N"
        % (n3, remaining[cmp_rows].max(), LATE, remaining[late_rows].max(), rms_norm(remaining[cmp_rows])))
    if len(ref_links) >= 4:
        f0 = runs[ref_links[-4]]
        p0 = observed_order(f0, f1, f2, all_rows, max_norm)
        p0_used = min(max(p0, 0.5), 4.0) if math.isfinite(p0) else 1.0
        ref0 = extrapolate(f1, f2, p0_used)
        spread = np.abs(magnitude(ref0) - ref_mag)
        say("  previous triple (N = %d, %d, %d): p = %.3f; its F_inf differs by max %.3f N "
            "(t >= %g s: %.3f N)" % (ref_links[-4], n1, n2, p0, spread[cmp_rows].max(), LATE,
                                     spread[late_rows].max()))
        unc = np.maximum(remaining, spread)
        say("  uncertainty of F_inf (the larger of both, per row): max %.3f N (%.1e of max |F_inf|), "
            "RMS %.3f N" % (unc[cmp_rows].max(), unc[cmp_rows].max() / ref_mag.max(),
                            rms_norm(unc[cmp_rows])))
    worst = int(cmp_rows[np.argmax(remaining[cmp_rows])])
    say("  largest remaining error at t = %.1f s; max |F_inf| = %.2f N" % (t[worst], ref_mag.max()))

    hs, vs = static_catenary_force()
    say()
    say("Static right-end force at t = 0 (before the end starts to accelerate):")
    say("  continuous catenary: H = %.3f, V = %.3f, |F| = %.3f N" % (hs, vs, math.hypot(hs, vs)))
    say("  (the first output row of this solver is t = 0+, after the end's acceleration jump:"
        " |F| = %.2f N at N = 10)" % math.hypot(tol10["H"][0], tol10["V"][0]))

    # MoorDyn.
    md_rows = []
    chain_static = {n: runs[n]["static"] for n in runs}
    chain_static[10] = tol10["static"]
    for nseg in segments:
        say()
        say("MoorDyn, %d segments, EA = %.3g N, BA = %g:" % (nseg, args.ea, args.ba))
        if args.dtm:
            if abs(INTERVAL / args.dtm - round(INTERVAL / args.dtm)) > 1e-9:
                sys.exit("--dtm must divide the output interval, %g s" % INTERVAL)
            acc = run_moordyn(workdir, nseg, args.dtm, args.ea, args.ba)
            if not acc["ok"]:
                sys.exit("MoorDyn failed at dtM = %g s: %s" % (args.dtm, acc["reason"]))
            stable = args.dtm
        else:
            say("  dtM search (halving from 1e-3 s, coupling every dtM):")
            acc, _, stable = search_dtm(workdir, nseg, args.ea, args.ba, args.agree,
                                        log=lambda s: say(s))
        core = run_moordyn(workdir, nseg, acc["dtm"], args.ea, args.ba, couple=INTERVAL, hold=True,
                           tag="_core")
        acc["core_s"] = core["loop_s"] if core["ok"] else float("nan")
        sh, sv = acc["static"]
        line = "  dtM = %.4g s (largest that ran: %.4g s); initial-condition solve %.2f s; " \
               "static |F| = %.3f N" % (acc["dtm"], stable, acc["init_s"], math.hypot(sh, sv))
        expected = math.hypot(hs, vs)
        if nseg in chain_static and chain_static[nseg][0] is not None:
            ch, cv = chain_static[nseg]
            expected = math.hypot(ch, cv)
            line += " (this solver's N = %d links: %.3f N)" % (nseg, expected)
        say(line)
        if abs(math.hypot(sh, sv) - expected) > 0.01 * expected:
            say("  WARNING: MoorDyn's static initial condition is off by more than 1%: "
                "its initial-condition solve did not converge")
        say("  end node mass %.3f kg; 10 s loop %.3f s, of which MoorDyn's own steps %.3f s "
            "(same dtM, fairlead held still, coupled every %g s)"
            % (acc["node_mass"], acc["loop_s"], acc["core_s"], INTERVAL))
        if acc.get("ic_residual"):
            say("  MoorDyn's initial-condition log: %s" % acc["ic_residual"])
        md_rows.append(acc)

    # Table.
    def errors(f):
        d = magnitude(f) - ref_mag
        return (max_norm(d[cmp_rows]), rms_norm(d[cmp_rows]), max_norm(d[late_rows]), rms_norm(d[late_rows]))

    fmax = ref_mag.max()
    table = []
    for r in md_rows:
        settings = "dtM %.3g s, EA %.0e N, BA %g, RK2" % (r["dtm"], args.ea, args.ba)
        table.append(("MoorDyn %d seg., support force" % r["segments"], settings,
                      r["loop_s"], r["init_s"], errors(r["support"])))
        table.append(("MoorDyn %d seg., Step() force only" % r["segments"], "same run",
                      float("nan"), float("nan"), errors(r["step"])))
    table.append(("this solver N = 10", "M = 5, T = 0.0125 s (seed)", seed["solve_s"],
                  seed["process_s"] - seed["solve_s"], errors(seed)))
    table.append(("this solver N = 10", "tolerance 1e-10", tol10["solve_s"],
                  tol10["process_s"] - tol10["solve_s"], errors(tol10)))
    for n in ref_links:
        mark = " *" if n in (n1, n2, n3) else ""
        table.append(("this solver N = %d%s" % (n, mark), "tolerance 1e-10", runs[n]["solve_s"],
                      runs[n]["process_s"] - runs[n]["solve_s"], errors(runs[n])))

    say()
    say("Right-end force magnitude against the continuous estimate |F_inf| (max |F_inf| = %.1f N)" % fmax)
    say("rows t = 0.1 ... 10 s (all) and t >= %g s (late); wall = the 10 s simulation;" % LATE)
    say("other = MoorDyn's initial-condition solve, or this solver's process time beyond its solve")
    head = "%-34s %-34s %9s %8s | %9s %8s %8s | %9s %8s %8s" % (
        "method", "settings", "wall (s)", "other", "max all", "rel", "RMS", "max late", "rel", "RMS")
    say(head)
    say("-" * len(head))
    for name, settings, wall, other, (ma, ra, ml, rl) in table:
        w = "%9.3f" % wall if math.isfinite(wall) else "%9s" % "-"
        o = "%8.3f" % other if math.isfinite(other) else "%8s" % "-"
        say("%-34s %-34s %s %s | %9.3f %8.1e %8.3f | %9.3f %8.1e %8.3f" % (
            name, settings, w, o, ma, ma / fmax, ra, ml, ml / fmax, rl))
    say("(* used for the continuous estimate: their differences to it are not independent)")
    say("support force = Step() force minus the fairlead node's inertia (m a, prescribed a);")
    say("MoorDyn wall includes the Python coupling call every dtM; its own stepping is printed above.")

    if not args.workdir:
        shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()

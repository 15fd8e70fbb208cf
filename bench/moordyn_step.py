#!/usr/bin/env python3
"""Cost of one host step: this solver's C ABI (chain_step) and MoorDyn's Step, one process.

Two lines, each built for both programs from the same data: scenes/mooring_seabed.toml's
line (500 m of chain at 800 N/m, 50 links, the anchor on a seabed, the fairlead heaving
2 m at 0.6 rad/s, the heave ramped up from rest) at host steps of 0.05 s, and example 1's
chain (N = 10) at 0.0125 s.
This solver runs a TOML scene with its moving end `coupled = true` through
libchain_capi.so (ctypes); MoorDyn runs a v2 input file through its Python wheel, at the
largest dtM that does not blow up and agrees with dtM/2. Both start from their own static
solution and are stepped alternately in the same loop, each call timed. See
bench/README.md ("Cost of a host step against MoorDyn's Step").

    python3 bench/moordyn_step.py [--lib PATH] [--cases seabed,example1] [--rounds 3]

Needs numpy and moordyn (pip install moordyn==2.7.2 numpy) and the release build of the
C ABI (cargo build --release -p chain_capi).
"""

import argparse
import ctypes
import math
import os
import shutil
import sys
import tempfile
import time

try:
    import numpy as np
except ImportError:
    sys.exit("numpy is not installed: pip install moordyn==2.7.2 numpy")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from moordyn_compare import CapturedOutput  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_LIB = os.path.join(REPO, "target", "release", "libchain_capi.so")


# ------------------------------------------------------------------- the two lines

RAMP = 5.0  # s: the seabed line's heave is ramped up by 1 - exp(-(t/RAMP)^2)


def heave(t):
    """scenes/mooring_seabed.toml's fairlead heave, 2 sin(0.6 t), ramped up from rest:
    y = 200 + 2 r(t) sin(0.6 t), r = 1 - exp(-(t/5)^2) (r > 1 - 1e-7 from 20 s on).
    (x, y) in the scene's plane: position, velocity, acceleration."""
    s, c = math.sin(0.6 * t), math.cos(0.6 * t)
    e = math.exp(-(t / RAMP) ** 2)
    r = 1.0 - e
    r1 = e * 2.0 * t / RAMP ** 2
    r2 = e * (2.0 / RAMP ** 2 - 4.0 * t * t / RAMP ** 4)
    return ((400.0, 200.0 + 2.0 * r * s), (0.0, 2.0 * (r1 * s + 0.6 * r * c)),
            (0.0, 2.0 * (r2 * s + 1.2 * r1 * c - 0.36 * r * s)))


def heave_unramped(t):
    """scenes/mooring_seabed.toml's heave as it is, 1.2 m/s at t = 0 (--no-ramp)."""
    s, c = math.sin(0.6 * t), math.cos(0.6 * t)
    return (400.0, 200.0 + 2.0 * s), (0.0, 1.2 * c), (0.0, -0.72 * s)


def example1_end(t):
    """Example 1's right end (scenes/example1.toml)."""
    c1, s1 = math.cos(0.5 * t), math.sin(0.5 * t)
    c2, s2 = math.cos(1.25 * t), math.sin(1.25 * t)
    return ((30.0 + 5.0 * c1, 20.0 + 3.0 * c2), (-2.5 * s1, -3.75 * s2),
            (-1.25 * c1, -4.6875 * c2))


CASES = {
    "seabed": {
        "title": "scenes/mooring_seabed.toml's line (N = 50, seabed), host step 0.05 s",
        "links": 50, "length": 500.0, "weight": 800.0, "gravity": 9.81,
        "left": (0.0, 0.0),
        "right": ("400", "200 + 2*(1 - exp(-(t/5)^2))*sin(0.6*t)"),
        "extra": "[seabed]\nheight = 0.0\n",
        "solver": "tolerance = 1e-9",
        "motion": heave,
        "host": 0.05, "duration": 60.0, "late": 20.0,
        "absurd": 1e7,  # N: 40 times the largest force of the run
        # MoorDyn: the scene's plane is its x-z plane, shifted down by 200 m so that the
        # fairlead is at the surface and the anchor on the seabed at WtrDpth = 200 m.
        "md": {"segments": 50, "diam": 0.1, "ea": 1e9, "ba": -1.0, "shift": -200.0,
               "depth": 200.0, "kbot": 3.0e6, "cbot": 3.0e5,
               # the static solve runs to TmaxIC (threshIC far below what it reaches):
               # with the default threshIC it stops early (see bench/README.md)
               "ic_thresh": 1e-9, "ic_tmax": 100.0},
    },
    "example1": {
        "title": "example 1's chain (N = 10), host step 0.0125 s",
        "links": 10, "length": 47.0, "weight": 50.0, "gravity": 9.81,
        "left": (0.0, 0.0),
        "right": ("30 + 5*cos(0.5*t)", "20 + 3*cos(1.25*t)"),
        "extra": "",
        "solver": "terms = 5\ntolerance = 1e-10",
        "motion": example1_end,
        "host": 0.0125, "duration": 10.0, "late": 2.0,
        "absurd": 1e5,
        # bench/moordyn_compare.py's model: no seabed contact (WtrDpth 1000 m), MoorDyn's
        # default static solve at the dynamic dtM
        "md": {"segments": 10, "diam": 0.05, "ea": 1e8, "ba": -1.0, "shift": 0.0,
               "depth": 1000.0, "kbot": 3.0e6, "cbot": 3.0e5,
               "ic_thresh": None, "ic_tmax": None},
    },
}

SCENE = """# written by bench/moordyn_step.py
[chain]
links = {links}
length = {length!r}
weight = {weight!r}
gravity = {gravity!r}

[left]
x = "{lx!r}"
y = "{ly!r}"

[right]
x = "{rx}"
y = "{ry}"
coupled = true

{extra}
[solver]
{solver}

[output]
duration = {duration!r}
interval = 0.1
"""

MOORDYN_INPUT = """--------------------- MoorDyn Input File ------------------------------------
{title} (written by bench/moordyn_step.py)
----------------------- LINE TYPES ------------------------------------------
TypeName   Diam    Mass/m     EA         BA/-zeta    EI         Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)    (-)    (-)    (-)     (-)
chain      {diam!r}   {mass!r}   {ea!r}   {ba!r}   0.0   0.0   0.0   0.0   0.0
----------------------- POINTS ----------------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)  (-)         (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1    Fixed       {ax!r}   0.0   {az!r}   0   0   0   0
2    Coupled     {fx!r}   0.0   {fz!r}   0   0   0   0
----------------------- LINES -----------------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  Outputs
(#)  (name)     (#)      (#)      (m)       (-)      (-)
1    chain      1        2        {length!r}   {segments}   -
----------------------- OPTIONS ---------------------------------------------
{dtm!r}   dtM         - mooring time step (s)
rk2       tScheme     - MoorDyn's default scheme
{gravity!r}   g
{depth!r}   WtrDpth     - the seabed is at z = -WtrDpth
0.0       rho         - no water: the weight is the scene's, no buoyancy
{kbot!r}   kBot        - seabed stiffness (Pa/m), MoorDyn's default
{cbot!r}   cBot        - seabed damping (Pa s/m), MoorDyn's default
{ic}0         writeLog
1         disableOutput - no console or file output while stepping
--------------------- need this line ----------------------------------------
"""


# --------------------------------------------------------------------- this solver

class Chain:
    """A coupled line of the C ABI (include/chain.h) through ctypes."""

    def __init__(self, lib, scene):
        self.lib = lib
        self.sys = lib.chain_create(scene.encode())
        if not self.sys:
            raise RuntimeError("chain_create: %s" % lib.chain_last_error().decode())
        D3 = ctypes.c_double * 3
        self.x, self.xd, self.f = D3(), D3(), D3()
        self.t, self.dt = ctypes.c_double(0.0), ctypes.c_double(0.0)

    def check(self, code, what):
        if code != 0:
            raise RuntimeError("%s: code %d, %s" % (what, code, self.lib.chain_last_error().decode()))

    def init(self, x, xd):
        self.x[:] = x
        self.xd[:] = xd
        self.check(self.lib.chain_init(self.sys, self.x, self.xd), "chain_init")
        self.t.value = 0.0

    def fairlead(self):
        """(H, V) magnitudes at the coupled point (chain_get_fast_tens)."""
        n = ctypes.c_int(1)
        h, v, ah, av = (ctypes.c_double(), ctypes.c_double(), ctypes.c_double(), ctypes.c_double())
        self.check(self.lib.chain_get_fast_tens(self.sys, ctypes.byref(n), ctypes.byref(h),
                                                ctypes.byref(v), ctypes.byref(ah),
                                                ctypes.byref(av)), "chain_get_fast_tens")
        return h.value, v.value

    def close(self):
        if self.sys:
            self.lib.chain_close(self.sys)
            self.sys = None


def load_lib(path):
    lib = ctypes.CDLL(path)
    P = ctypes.POINTER(ctypes.c_double)
    lib.chain_create.restype = ctypes.c_void_p
    lib.chain_create.argtypes = [ctypes.c_char_p]
    lib.chain_init.argtypes = [ctypes.c_void_p, P, P]
    lib.chain_step.argtypes = [ctypes.c_void_p, P, P, P, P, P]
    lib.chain_get_fast_tens.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int), P, P, P, P]
    lib.chain_ncoupled_dof.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint)]
    lib.chain_close.argtypes = [ctypes.c_void_p]
    lib.chain_last_error.restype = ctypes.c_char_p
    return lib


def write_scene(case, workdir):
    path = os.path.join(workdir, "chain_%s.toml" % case["name"])
    with open(path, "w") as f:
        f.write(SCENE.format(links=case["links"], length=case["length"], weight=case["weight"],
                             gravity=case["gravity"], lx=case["left"][0], ly=case["left"][1],
                             rx=case["right"][0], ry=case["right"][1], extra=case["extra"],
                             solver=case["solver"], duration=case["duration"]))
    return path


# ------------------------------------------------------------------------- MoorDyn

def md_dtm(host, n):
    """A dtM that makes MoorDyn's Step take exactly n substeps of a host step: host/n,
    1e-9 larger so that the last substep takes the remainder instead of a rounding
    residue (Step substeps min(dtM, what is left) until nothing is left)."""
    return host / n * (1.0 + 1e-9)


def write_moordyn(case, workdir, dtm, tag=""):
    md = case["md"]
    lx, ly = case["left"]
    (rx, ry), _, _ = case["motion"](0.0)
    ic = ""
    if md["ic_thresh"] is not None:
        ic += "%r   threshIC    - static solve: relative change to stop at\n" % md["ic_thresh"]
    if md["ic_tmax"] is not None:
        ic += "%r   TmaxIC      - static solve: longest pseudo-time (s)\n" % md["ic_tmax"]
    path = os.path.join(workdir, "md_%s%s.txt" % (case["name"], tag))
    with open(path, "w") as f:
        f.write(MOORDYN_INPUT.format(
            title=case["title"], diam=md["diam"], mass=case["weight"] / case["gravity"],
            ea=md["ea"], ba=md["ba"], ax=lx, az=ly + md["shift"], fx=rx, fz=ry + md["shift"],
            length=case["length"], segments=md["segments"], dtm=dtm, gravity=case["gravity"],
            depth=md["depth"], kbot=md["kbot"], cbot=md["cbot"], ic=ic))
    return path


class MoorDynLine:
    """The same line in MoorDyn at dtM = dtm."""

    def __init__(self, case, workdir, dtm, log, tag=""):
        import moordyn
        self.md = moordyn
        self.path = write_moordyn(case, workdir, dtm, tag)
        self.log = log
        self.shift = case["md"]["shift"]
        self.segments = case["md"]["segments"]
        with CapturedOutput(log):
            self.sys = moordyn.Create(self.path)

    def point(self, p):
        return [p[0], 0.0, p[1] + self.shift]

    def init(self, x, xd):
        """MoorDyn's Init (its static solve) with the point at x, moving with xd."""
        with CapturedOutput(self.log):
            err = self.md.Init(self.sys, self.point(x), [xd[0], 0.0, xd[1]])
            if err:
                raise RuntimeError("MoorDyn Init returned %d" % err)
        line = self.md.GetLine(self.sys, 1)
        mass = self.md.GetLineNodeM(line, self.segments)
        self.node_mass = (mass[0][0], mass[2][2])
        # the force on the coupled point right after the static solve (a step of 0 s
        # returns the forces without stepping)
        f = self.md.Step(self.sys, self.point(x), [0.0, 0.0, 0.0], 0.0, 0.0)
        return f[0], f[2]

    def close(self):
        if self.sys is not None:
            with CapturedOutput(self.log):
                self.md.Close(self.sys)
            self.sys = None


def ic_residual(log):
    """MoorDyn's last 'Remaining error' line in a log."""
    last = ""
    with open(log) as f:
        for text in f:
            if text.startswith("Remaining error after"):
                last = text.strip()
    return last


def run_moordyn_only(case, workdir, n):
    """MoorDyn alone over the case's duration, Step every host step with n substeps.
    Returns the forces on the point at every host step (NaN from where it blew up) and why
    it stopped."""
    host, motion = case["host"], case["motion"]
    steps = int(round(case["duration"] / host))
    log = os.path.join(workdir, "md_%s_n%d.log" % (case["name"], n))
    line = MoorDynLine(case, workdir, md_dtm(host, n), log, tag="_n%d" % n)
    forces = np.full((steps, 2), np.nan)
    reason = ""
    try:
        p0, v0, _ = motion(0.0)
        line.init(p0, v0)
        t = 0.0
        for k in range(steps):
            (xa, ya), _, _ = motion(t)
            (xb, yb), _, _ = motion(t + host)
            v = [(xb - xa) / host, 0.0, (yb - ya) / host]
            try:
                f = line.md.Step(line.sys, line.point((xa, ya)), v, t, host)
            except RuntimeError as e:
                reason = "error at t = %.2f s (%s)" % (t, e)
                break
            t += host
            if not (math.isfinite(f[0]) and math.isfinite(f[2])) or math.hypot(f[0], f[2]) > case["absurd"]:
                reason = "blew up at t = %.2f s" % t
                break
            forces[k] = (f[0], f[2])
    except RuntimeError as e:
        reason = "error: %s" % e
    finally:
        line.close()
    return forces, reason


def search_substeps(case, workdir, agree, say):
    """The largest dtM = host/n whose run over the case's duration does not blow up and
    agrees with the run at dtM/2: the largest difference of |F| over the host steps below
    `agree` times the largest |F|. n runs over a ladder (ratios up to 1.33), then every n
    between the last one that failed and the first that passed."""
    ladder = [1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 120, 150,
              200, 250, 300, 400, 500, 600, 800, 1000]
    runs = {}

    def run(n):
        if n not in runs:
            runs[n] = run_moordyn_only(case, workdir, n)
        return runs[n]

    def passes(n):
        forces, reason = run(n)
        dtm = case["host"] / n
        if reason:
            say("    dtM = %-10.4g (%4d substeps): %s" % (dtm, n, reason))
            return False
        half, reason2 = run(2 * n)
        if reason2:
            say("    dtM = %-10.4g (%4d substeps): ran, but dtM/2 did not: %s" % (dtm, n, reason2))
            return False
        a, b = np.hypot(forces[:, 0], forces[:, 1]), np.hypot(half[:, 0], half[:, 1])
        diff = float(np.max(np.abs(a - b)))
        rel = diff / float(np.max(b))
        say("    dtM = %-10.4g (%4d substeps): ran; against dtM/2: max ||F| difference| %.4g N"
            " (%.2g of max |F|)" % (dtm, n, diff, rel))
        return rel < agree

    failed = 0
    for n in ladder:
        if passes(n):
            for m in range(failed + 1, n):
                if passes(m):
                    return m
            return n
        failed = n
    sys.exit("no dtM down to %g s gave a converged MoorDyn run" % (case["host"] / ladder[-1]))


# ---------------------------------------------------------------- side by side

def side_by_side(case, lib, workdir, n):
    """One round: both lines initialised, then stepped alternately, each call timed.
    Returns the timings (ns per host step) and the forces of both."""
    host, motion = case["host"], case["motion"]
    steps = int(round(case["duration"] / host))
    scene = write_scene(case, workdir)
    chain = Chain(lib, scene)
    md = MoorDynLine(case, workdir, md_dtm(host, n), os.path.join(workdir, "md_%s.log" % case["name"]))
    ours_ns = np.zeros(steps, dtype=np.int64)
    md_ns = np.zeros(steps, dtype=np.int64)
    ours_f = np.zeros((steps, 2))
    md_f = np.zeros((steps, 2))
    times = np.zeros(steps)
    perf = time.perf_counter_ns
    try:
        p0, v0, _ = motion(0.0)
        t0 = perf()
        chain.init((p0[0], 0.0, p0[1]), (v0[0], 0.0, v0[1]))
        ours_init = (perf() - t0) * 1e-9
        t0 = perf()
        md_static = md.init(p0, v0)
        md_init = (perf() - t0) * 1e-9
        step = lib.chain_step
        sysp, x, xd, f = chain.sys, chain.x, chain.xd, chain.f
        tp, dtp = ctypes.byref(chain.t), ctypes.byref(chain.dt)
        chain.dt.value = host
        md_step, md_sys = md.md.Step, md.sys
        t = 0.0
        for k in range(steps):
            (xa, ya), _, _ = motion(t)
            (xb, yb), (vbx, vby), _ = motion(t + host)
            x[0], x[1], x[2] = xb, 0.0, yb
            xd[0], xd[1], xd[2] = vbx, 0.0, vby
            mx = md.point((xa, ya))
            mv = [(xb - xa) / host, 0.0, (yb - ya) / host]

            def ours():
                s = perf()
                code = step(sysp, x, xd, f, tp, dtp)
                ours_ns[k] = perf() - s
                if code != 0:
                    raise RuntimeError("chain_step at t = %g s: code %d, %s"
                                       % (t, code, lib.chain_last_error().decode()))

            def theirs():
                s = perf()
                g = md_step(md_sys, mx, mv, t, host)
                md_ns[k] = perf() - s
                md_f[k] = (g[0], g[2])

            if k % 2:
                theirs()
                ours()
            else:
                ours()
                theirs()
            ours_f[k] = (f[0], f[2])
            t = chain.t.value  # t + host, as the library adds it
            times[k] = t
    finally:
        chain.close()
        md.close()
    out = {"ours_ns": ours_ns, "md_ns": md_ns, "ours_f": ours_f, "md_f": md_f, "t": times,
           "ours_init": ours_init, "md_init": md_init, "md_static": md_static,
           "node_mass": md.node_mass, "ic": ic_residual(md.log)}
    return out


def moordyn_fine(case, workdir, n):
    """MoorDyn coupled every dtM (the fairlead on the same piecewise-linear path through
    the motion's positions every dtM, not every host step): the forces at the host steps."""
    host, motion = case["host"], case["motion"]
    steps = int(round(case["duration"] / host))
    line = MoorDynLine(case, workdir, md_dtm(host, n), os.path.join(workdir, "md_%s_fine.log" % case["name"]),
                       tag="_fine")
    forces = np.zeros((steps, 2))
    try:
        p0, v0, _ = motion(0.0)
        line.init(p0, v0)
        sub = host / n
        t = 0.0
        for k in range(steps):
            for j in range(n):
                ta = t + j * sub
                tb = t + (j + 1) * sub if j + 1 < n else t + host
                (xa, ya), _, _ = motion(ta)
                (xb, yb), _, _ = motion(tb)
                g = line.md.Step(line.sys, line.point((xa, ya)), [(xb - xa) / (tb - ta), 0.0,
                                 (yb - ya) / (tb - ta)], ta, tb - ta)
            forces[k] = (g[0], g[2])
            t += host
    finally:
        line.close()
    return forces


def call_overheads(lib, case, workdir):
    """ns per call of a chain query through ctypes (chain_ncoupled_dof) and of MoorDyn's
    Step with dt = 0 (which returns the forces without stepping): what the Python side
    adds to each timed call, roughly."""
    scene = write_scene(case, workdir)
    chain = Chain(lib, scene)
    n = ctypes.c_uint()
    nd = ctypes.byref(n)
    reps = 20000
    fn = lib.chain_ncoupled_dof
    s = time.perf_counter_ns()
    for _ in range(reps):
        fn(chain.sys, nd)
    ours = (time.perf_counter_ns() - s) / reps
    chain.close()
    md = MoorDynLine(case, workdir, md_dtm(case["host"], 1), os.path.join(workdir, "md_overhead.log"),
                     tag="_overhead")
    # no static solve needed for a call that does not step
    with CapturedOutput(md.log):
        md.md.Init_NoIC(md.sys, md.point(case["motion"](0.0)[0]), [0.0, 0.0, 0.0])
    x, v = md.point(case["motion"](0.0)[0]), [0.0, 0.0, 0.0]
    step = md.md.Step
    s = time.perf_counter_ns()
    for _ in range(reps):
        step(md.sys, x, v, 0.0, 0.0)
    theirs = (time.perf_counter_ns() - s) / reps
    md.close()
    return ours, theirs


# ------------------------------------------------------------------------ report

def force_differences(a, b, rows):
    """max and RMS over rows of |a - b| (vector) and of ||a| - |b||, N."""
    d = np.hypot(a[rows, 0] - b[rows, 0], a[rows, 1] - b[rows, 1])
    m = np.abs(np.hypot(a[rows, 0], a[rows, 1]) - np.hypot(b[rows, 0], b[rows, 1]))
    return (float(d.max()), float(np.sqrt(np.mean(d * d))), float(m.max()),
            float(np.sqrt(np.mean(m * m))))


def run_case(name, lib, args, workdir, say):
    case = dict(CASES[name], name=name)
    md = case["md"] = dict(case["md"])
    if name == "seabed" and args.ea is not None:
        md["ea"] = args.ea
    if name == "seabed" and args.ba is not None:
        md["ba"] = args.ba
    if args.ic_default:
        md["ic_thresh"] = md["ic_tmax"] = None
    if name == "seabed" and args.no_ramp:
        case["motion"] = heave_unramped
        case["right"] = ("400", "200 + 2*sin(0.6*t)")
        case["title"] += ", the heave not ramped (--no-ramp)"
    host = case["host"]
    steps = int(round(case["duration"] / host))
    say("=" * 100)
    say(case["title"])
    say("  this solver: N = %d, %s, through %s" % (case["links"], case["solver"].replace("\n", ", "),
                                                    os.path.basename(args.lib)))
    say("  MoorDyn: %d segments, EA %.3g N, BA %g, Diam %g m, WtrDpth %g m, rho 0, kBot %g, cBot %g, RK2"
        % (md["segments"], md["ea"], md["ba"], md["diam"], md["depth"], md["kbot"], md["cbot"]))
    say("  %d host steps of %g s (%g s)" % (steps, host, case["duration"]))

    fixed = args.substeps_seabed if name == "seabed" else args.substeps_example1
    if fixed:
        n = fixed
        say("  MoorDyn substeps per host step given: %d (dtM = %.4g s)" % (n, host / n))
    else:
        say("  dtM search (MoorDyn alone, Step every host step, dtM = host step / n):")
        n = search_substeps(case, workdir, args.agree, say)
    dtm = host / n
    say("  dtM = %.4g s: %d substeps per host step" % (dtm, n))

    rounds = []
    for r in range(args.rounds):
        try:
            res = side_by_side(case, lib, workdir, n)
        except RuntimeError as e:
            say("  the side-by-side run failed: %s" % e)
            return None
        rounds.append(res)
        late = res["t"] >= case["late"] - 1e-9
        o, m = res["ours_ns"] * 1e-3, res["md_ns"] * 1e-3
        say("  round %d: this solver %.1f us per host step (median %.1f; t >= %g s: %.1f), "
            "MoorDyn %.1f us (median %.1f; t >= %g s: %.1f): MoorDyn / this solver = %.2f"
            % (r + 1, o.mean(), np.median(o), case["late"], o[late].mean(), m.mean(), np.median(m),
               case["late"], m[late].mean(), m.mean() / o.mean()))
    first = rounds[0]
    say("  initialisation: this solver's chain_init %.4f s; MoorDyn's Init (its static solve) "
        "%.3f s; %s" % (first["ours_init"], first["md_init"], first["ic"]))

    # Forces: this solver's force of the line on the point; MoorDyn's Step force is the
    # net force on the fairlead node (the last segment's tension and the node's weight)
    # without the node's inertia: the line's force on the point is that minus m a.
    mx, mz = first["node_mass"]
    acc = np.array([case["motion"](t)[2] for t in first["t"]])
    md_line = first["md_f"] - np.column_stack((mx * acc[:, 0], mz * acc[:, 1]))
    ours = first["ours_f"]
    fmax = float(np.max(np.hypot(ours[:, 0], ours[:, 1])))
    rows_all = np.arange(steps)
    rows_late = np.nonzero(first["t"] >= case["late"] - 1e-9)[0]

    static_chain = Chain(lib, write_scene(case, workdir))
    p0, _, _ = case["motion"](0.0)
    static_chain.init((p0[0], 0.0, p0[1]), (0.0, 0.0, 0.0))
    sh, sv = static_chain.fairlead()
    static_chain.close()
    mh, mv = first["md_static"]
    say("  static force on the fairlead: this solver (H, V) = (%.1f, %.1f) N, |F| %.1f N; "
        "MoorDyn (%.1f, %.1f) N, |F| %.1f N; |F| differs by %.1f N (%.2g)"
        % (sh, sv, math.hypot(sh, sv), abs(mh), abs(mv), math.hypot(mh, mv),
           math.hypot(mh, mv) - math.hypot(sh, sv), (math.hypot(mh, mv) - math.hypot(sh, sv)) / math.hypot(sh, sv)))
    diffs = {}
    for label, rows in (("all host steps", rows_all), ("t >= %g s" % case["late"], rows_late)):
        d = force_differences(ours, md_line, rows)
        d_raw = force_differences(ours, first["md_f"], rows)
        diffs[label] = d
        say("  force on the point, this solver against MoorDyn (Step force - m a), %s: vector max %.1f N"
            " (%.2g of max |F| %.0f N), RMS %.1f N; |F| max %.1f N, RMS %.1f N"
            % (label, d[0], d[0] / fmax, fmax, d[1], d[2], d[3]))
        say("      (Step force without the node's inertia, m = %.1f kg: vector max %.1f N, RMS %.1f N)"
            % (mz, d_raw[0], d_raw[1]))
    if not args.no_fine:
        fine = moordyn_fine(case, workdir, n)
        fine_line = fine - np.column_stack((mx * acc[:, 0], mz * acc[:, 1]))
        for label, rows in (("all host steps", rows_all), ("t >= %g s" % case["late"], rows_late)):
            d = force_differences(fine_line, md_line, rows)
            e = force_differences(ours, fine_line, rows)
            say("  MoorDyn coupled every dtM against every host step, %s: vector max %.1f N, RMS %.1f N;"
                " this solver against it: max %.1f N, RMS %.1f N" % (label, d[0], d[1], e[0], e[1]))
        # The coupling's share in phase with the point's vertical acceleration: a fit
        # dz = k a_z of the vertical difference (every host step - every dtM) after the start.
        dz = (md_line - fine_line)[rows_late, 1]
        az = acc[rows_late, 1]
        k = float(np.dot(az, dz) / np.dot(az, az))
        say("  every host step - every dtM, vertical, t >= %g s: RMS %.1f N; fit to k a_z: k = %.1f kg, "
            "residual RMS %.1f N (sqrt(EA m) dt/2 = %.1f kg)"
            % (case["late"], float(np.sqrt(np.mean(dz * dz))), k,
               float(np.sqrt(np.mean((dz - k * az) ** 2))),
               math.sqrt(md["ea"] * case["weight"] / case["gravity"]) * host / 2.0))

    # Every round computes the same steps (both programs are deterministic); per host
    # step the fastest of the rounds leaves out the machine's interruptions (a preempted
    # call takes milliseconds on a shared machine).
    for r in rounds[1:]:
        if not (np.array_equal(r["ours_f"], first["ours_f"]) and np.array_equal(r["md_f"], first["md_f"])):
            say("  WARNING: the rounds' forces differ: the per-step minima compare different work")
    ours_min = np.min([r["ours_ns"] for r in rounds], axis=0) * 1e-3
    md_min = np.min([r["md_ns"] for r in rounds], axis=0) * 1e-3
    late = first["t"] >= case["late"] - 1e-9
    summary = {"ours": ours_min.mean(), "md": md_min.mean(), "ours_med": float(np.median(ours_min)),
               "md_med": float(np.median(md_min)), "ours_late": ours_min[late].mean(),
               "md_late": md_min[late].mean()}
    say("  per host step, the fastest of %d rounds: this solver %.1f us (median %.1f; t >= %g s: %.1f), "
        "MoorDyn %.1f us (median %.1f; t >= %g s: %.1f); MoorDyn / this solver: %.2f (medians %.2f; "
        "t >= %g s: %.2f)" % (len(rounds), summary["ours"], summary["ours_med"], case["late"],
                              summary["ours_late"], summary["md"], summary["md_med"], case["late"],
                              summary["md_late"], summary["md"] / summary["ours"],
                              summary["md_med"] / summary["ours_med"], case["late"],
                              summary["md_late"] / summary["ours_late"]))
    return dict(summary, name=name, n=n, dtm=dtm, diffs=diffs, fmax=fmax, late=case["late"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lib", default=DEFAULT_LIB, help="libchain_capi.so (default %(default)s)")
    ap.add_argument("--cases", default="seabed,example1", help="seabed, example1 or both (default)")
    ap.add_argument("--rounds", type=int, default=3, help="timed rounds side by side (default 3)")
    ap.add_argument("--ea", type=float, help="MoorDyn EA of the seabed line, N (default 1e9)")
    ap.add_argument("--ba", type=float,
                    help="MoorDyn BA of the seabed line: N s, or minus the fraction of critical (default -1)")
    ap.add_argument("--substeps-seabed", type=int,
                    help="MoorDyn substeps per host step for the seabed line instead of the search")
    ap.add_argument("--substeps-example1", type=int,
                    help="MoorDyn substeps per host step for example 1 instead of the search")
    ap.add_argument("--agree", type=float, default=0.01,
                    help="dtM search: allowed max ||F(dtM)| - |F(dtM/2)|| relative to max |F| (default 0.01)")
    ap.add_argument("--ic-default", action="store_true",
                    help="MoorDyn's default static solve (threshIC, TmaxIC) for the seabed line too")
    ap.add_argument("--no-ramp", action="store_true",
                    help="the seabed line's heave as in the scene, 1.2 m/s at t = 0, for both")
    ap.add_argument("--no-fine", action="store_true",
                    help="skip the MoorDyn run coupled every dtM (the coupling's share of the differences)")
    ap.add_argument("--workdir", help="keep the scenes, MoorDyn inputs and logs here")
    args = ap.parse_args()

    try:
        import moordyn  # noqa: F401
        from importlib.metadata import version
        md_version = version("moordyn")
    except ImportError:
        sys.exit("moordyn is not installed: pip install moordyn==2.7.2 numpy")
    if not os.path.isfile(args.lib):
        sys.exit("%s not found: cargo build --release -p chain_capi" % args.lib)
    lib = load_lib(args.lib)
    workdir = args.workdir or tempfile.mkdtemp(prefix="moordyn_step_")
    os.makedirs(workdir, exist_ok=True)
    say = lambda s="": print(s, flush=True)  # noqa: E731
    say("moordyn %s, numpy %s, Python %s; %s" % (md_version, np.__version__, sys.version.split()[0], args.lib))

    try:
        results = []
        for name in [c.strip() for c in args.cases.split(",") if c.strip()]:
            if name not in CASES:
                sys.exit("unknown case %r (seabed, example1)" % name)
            result = run_case(name, lib, args, workdir, say)
            if result is not None:
                results.append(result)

        ours_call, md_call = call_overheads(lib, dict(CASES["example1"], name="example1"), workdir)
        say("=" * 100)
        say("Call overheads from Python: a chain query through ctypes %.2f us; moordyn.Step with dt = 0 %.2f us"
            % (ours_call * 1e-3, md_call * 1e-3))
        say()
        say("| line | host step | MoorDyn dtM (substeps) | this solver (us per host step) | MoorDyn (us) "
            "| MoorDyn / this solver | force difference after the start, max / RMS (N) |")
        say("| --- | --- | --- | --- | --- | --- | --- |")
        for r in results:
            case = CASES[r["name"]]
            d = r["diffs"]["t >= %g s" % r["late"]]
            say("| %s | %g s | %.4g s (%d) | %.1f (median %.1f) | %.1f (median %.1f) | %.2f (medians %.2f) "
                "| %.0f / %.0f (t >= %g s; %.2g / %.2g of max abs(F)) |" % (
                    r["name"], case["host"], r["dtm"], r["n"], r["ours"], r["ours_med"], r["md"], r["md_med"],
                    r["md"] / r["ours"], r["md_med"] / r["ours_med"], d[0], d[1], r["late"],
                    d[0] / r["fmax"], d[1] / r["fmax"]))
    finally:
        if not args.workdir:
            shutil.rmtree(workdir, ignore_errors=True)

if __name__ == "__main__":
    main()

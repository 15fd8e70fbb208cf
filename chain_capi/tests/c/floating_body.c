/* A two-way coupled host of the C ABI, built and run by chain_capi/tests/floating_body.rs:
 * a floating body with surge and heave moored by the line of the scene file SCENE (its
 * coupled end is the fairlead, on the body), integrated by the host at its own step.
 *
 *   floating_body SCENE X0 Z0 DT DURATION [cubic]
 *
 * The body (mass M, position p = (x, z), velocity v) feels the line's force f and
 *
 *   F_body(t, p, v) = -K (p - p_eq) - C v + W(t),   W(t) = A sin(omega t) t^2 / (t^2 + tau^2),
 *
 * componentwise: K the surge (mooring) and heave (hydrostatic) stiffnesses, C the linear
 * dampings, W a wave force ramped in smoothly (it and its first two derivatives vanish at
 * t = 0). The body's weight and buoyancy are in the heave spring: p_eq is where the springs
 * alone hold the body, chosen from the line's static force f0 after chain_init (the
 * fairlead tension of chain_get_fast_tens) so that the body starts at rest in static
 * equilibrium with the line at p0 = (X0, Z0): p_eq = p0 - f0 / K.
 *
 * The scheme is Heun's (the explicit trapezoidal rule, second order) on the body's p and v.
 * An inextensible line's force depends on the fairlead's acceleration as well as on its
 * position and velocity (the links move with it: an added mass), so the body's
 * acceleration at each stage solves the algebraic loop M a = f(a) + F_body by a fixed-point
 * iteration of re-run steps, chain_step_acc(x, xd, xdd = a) -> f, a <- (f + F_body) / M,
 * which contracts by about the line's effective mass over M, until a changes by less than
 * ACC_TOL. Over each step the fairlead then follows the quintic Hermite interpolant through
 * the body's positions, velocities and accelerations at both ends, each stage's
 * acceleration is the monolithic system's at that stage's state, and the steps are Heun's
 * steps of the monolithic system (body and line): errors O(dt^2).
 *
 *   predictor: p* = p + dt v,  v* = v + dt a,  a* = loop at (t + dt, p*, v*)  (a new step)
 *   corrector: p1 = p + dt/2 (v + v*),  v1 = v + dt/2 (a + a*),
 *              a1 = loop at (t + dt, p1, v1)  (re-runs of the same step; the last accepted)
 *
 * init's sample has no acceleration, so the first step's path is cubic whatever xdd (its
 * loop converges at the second call); the body starts at rest with W, W' and W'' zero, so
 * the cubic's acceleration at that step's end is the body's to O(dt^3).
 *
 * With "cubic" the host runs the same Heun steps with chain_step (positions and velocities
 * only: cubic paths, one predictor and one corrector call a step). The line's force then
 * comes with the cubic's acceleration at the step's end, set by the two samples, not with
 * the body's: the cubic through the predictor's (p, v) and (p + dt v, v + dt a) ends with
 * acceleration 4 a, so the predicted force is off by the line's added mass times 3 a
 * however small dt is, and the scheme does not converge to the monolithic system.
 *
 * Output (numbers with %.17g): "body M KX KZ CX CZ AX AZ OMEGA TAU", "eq XEQ ZEQ F0X F0Z",
 * then "row t x z vx vz fx fz calls" at t = 0 and after every step (calls: the step's calls
 * of the line), "fairlead x y z" (the line's last node at the end) and "calls N" (the
 * line's steps and re-runs in all). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "chain.h"

/* The body: mass (kg), stiffnesses (N/m), dampings (N s/m), wave force amplitudes (N),
 * frequency (rad/s) and ramp time (s), surge then heave. The test passes the same numbers
 * to its reference and checks them against the "body" line. */
#define MASS 5000.0
#define KX 1000.0
#define KZ 20000.0
#define CX 1000.0
#define CZ 4000.0
#define AX 3000.0
#define AZ 5000.0
#define OMEGA 1.2
#define TAU 1.0
/* The algebraic loop's tolerance on the acceleration (m/s^2) and its iteration limit. */
#define ACC_TOL 1e-11
#define MAX_ITERATIONS 40

static const double K[2] = {KX, KZ};
static const double C[2] = {CX, CZ};
static const double A[2] = {AX, AZ};
static double p_eq[2];
static long calls = 0;

static void body_force(double t, const double p[2], const double v[2], double out[2]) {
    double ramp = t * t / (t * t + TAU * TAU);
    for (int i = 0; i < 2; i++) {
        out[i] = -K[i] * (p[i] - p_eq[i]) - C[i] * v[i] + A[i] * sin(OMEGA * t) * ramp;
    }
}

/* The plane's (x, z) as the ABI's three coordinates (y = 0). */
static void to3(const double p[2], double out[3]) {
    out[0] = p[0];
    out[1] = 0.0;
    out[2] = p[1];
}

/* The body's acceleration at t + dt with the fairlead at p, v: the fixed point of
 * a <- (f(a) + F_body) / M from the guess in a, each f the line's step from t to t + dt
 * (a new step when the line is at t, else a re-run of the step from t). Writes a, the
 * line's force f of the last call (whose xdd differs from a by at most ACC_TOL) and the
 * number of calls; returns a chain code, or 1 if the loop does not converge. */
static int loop_acc(ChainSystem *sys, double t, double dt, const double p[2],
                    const double v[2], double a[2], double f[2], int *iterations) {
    double x3[3], v3[3], a3[3], f3[3], fb[2];
    to3(p, x3);
    to3(v, v3);
    body_force(t + dt, p, v, fb);
    for (int k = 1; k <= MAX_ITERATIONS; k++) {
        double tt = t, hh = dt;
        to3(a, a3);
        int rc = chain_step_acc(sys, x3, v3, a3, f3, &tt, &hh);
        calls++;
        if (rc != CHAIN_OK) {
            fprintf(stderr, "chain_step_acc at t = %g: %d: %s\n", t, rc, chain_last_error());
            return rc;
        }
        f[0] = f3[0];
        f[1] = f3[2];
        double change = 0.0;
        for (int i = 0; i < 2; i++) {
            double next = (f[i] + fb[i]) / MASS;
            change = fmax(change, fabs(next - a[i]));
            a[i] = next;
        }
        if (change <= ACC_TOL) {
            *iterations = k;
            return CHAIN_OK;
        }
    }
    fprintf(stderr, "the acceleration's loop does not converge at t = %g\n", t);
    return 1;
}

/* A step of the "cubic" host with chain_step from t; writes the force at t + dt. */
static int cubic_step(ChainSystem *sys, double t, double dt, const double p[2],
                      const double v[2], double f[2]) {
    double x3[3], v3[3], f3[3], tt = t, hh = dt;
    to3(p, x3);
    to3(v, v3);
    int rc = chain_step(sys, x3, v3, f3, &tt, &hh);
    calls++;
    if (rc != CHAIN_OK) {
        fprintf(stderr, "chain_step at t = %g: %d: %s\n", t, rc, chain_last_error());
        return rc;
    }
    f[0] = f3[0];
    f[1] = f3[2];
    return CHAIN_OK;
}

int main(int argc, char **argv) {
    if (argc < 6 || argc > 7 || (argc == 7 && strcmp(argv[6], "cubic") != 0)) {
        fprintf(stderr, "usage: floating_body SCENE X0 Z0 DT DURATION [cubic]\n");
        return 2;
    }
    /* The body starts at rest with its fairlead at (X0, Z0). */
    double p[2] = {atof(argv[2]), atof(argv[3])}, v[2] = {0.0, 0.0};
    double dt = atof(argv[4]), duration = atof(argv[5]);
    int cubic = argc == 7;
    long steps = lround(duration / dt);
    if (!(dt > 0.0) || steps < 1 || fabs(steps * dt - duration) > 1e-9 * duration) {
        fprintf(stderr, "DURATION must be a whole number of steps DT > 0\n");
        return 2;
    }
    ChainSystem *sys = chain_create(argv[1]);
    if (sys == NULL) {
        fprintf(stderr, "chain_create: %s\n", chain_last_error());
        return 1;
    }
    double x3[3], v3[3];
    to3(p, x3);
    to3(v, v3);
    int rc = chain_init(sys, x3, v3);
    if (rc != CHAIN_OK) {
        fprintf(stderr, "chain_init: %d: %s\n", rc, chain_last_error());
        return 1;
    }
    /* The line's static force f0 at p0, from the fairlead tension's magnitudes: towards
     * the anchor horizontally and downwards (the fairlead is above the line's lowest
     * point). The springs' neutral position holds the body there: -K (p0 - p_eq) + f0 = 0;
     * at rest with W(0) = 0 its acceleration is zero. */
    int one = 1;
    double fair_h, fair_v, anch_h, anch_v, anchor[3];
    if (chain_get_fast_tens(sys, &one, &fair_h, &fair_v, &anch_h, &anch_v) != CHAIN_OK ||
        chain_get_line_node_pos(sys, 1, 0, anchor) != CHAIN_OK) {
        fprintf(stderr, "the static tension: %s\n", chain_last_error());
        return 1;
    }
    double f[2] = {anchor[0] < p[0] ? -fair_h : fair_h, -fair_v}, a[2] = {0.0, 0.0};
    for (int i = 0; i < 2; i++) {
        p_eq[i] = p[i] - f[i] / K[i];
    }
    printf("body %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", MASS, KX, KZ, CX,
           CZ, AX, AZ, OMEGA, TAU);
    printf("eq %.17g %.17g %.17g %.17g\n", p_eq[0], p_eq[1], f[0], f[1]);
    double t = 0.0;
    printf("row %.17g %.17g %.17g %.17g %.17g %.17g %.17g %d\n", t, p[0], p[1], v[0], v[1],
           f[0], f[1], 0);
    for (long n = 0; n < steps; n++) {
        double ps[2], vs[2], as[2], fs[2], fb[2], p1[2], v1[2];
        int its = 0, its1 = 0;
        for (int i = 0; i < 2; i++) {
            ps[i] = p[i] + dt * v[i];
            vs[i] = v[i] + dt * a[i];
        }
        if (cubic) {
            /* Heun with chain_step: the force at the predicted state, then the accepted
             * force at the corrected one (a re-run of the same step). */
            if (cubic_step(sys, t, dt, ps, vs, fs) != CHAIN_OK) {
                return 1;
            }
            body_force(t + dt, ps, vs, fb);
            for (int i = 0; i < 2; i++) {
                as[i] = (fs[i] + fb[i]) / MASS;
                p1[i] = p[i] + 0.5 * dt * (v[i] + vs[i]);
                v1[i] = v[i] + 0.5 * dt * (a[i] + as[i]);
            }
            if (cubic_step(sys, t, dt, p1, v1, f) != CHAIN_OK) {
                return 1;
            }
            body_force(t + dt, p1, v1, fb);
            for (int i = 0; i < 2; i++) {
                a[i] = (f[i] + fb[i]) / MASS;
            }
            its = its1 = 1;
        } else {
            /* The predictor's loop starts from the last acceleration, the corrector's from
             * the predictor's. */
            memcpy(as, a, sizeof as);
            if (loop_acc(sys, t, dt, ps, vs, as, fs, &its) != CHAIN_OK) {
                return 1;
            }
            for (int i = 0; i < 2; i++) {
                p1[i] = p[i] + 0.5 * dt * (v[i] + vs[i]);
                v1[i] = v[i] + 0.5 * dt * (a[i] + as[i]);
            }
            memcpy(a, as, sizeof a);
            if (loop_acc(sys, t, dt, p1, v1, a, f, &its1) != CHAIN_OK) {
                return 1;
            }
        }
        memcpy(p, p1, sizeof p);
        memcpy(v, v1, sizeof v);
        t = (n + 1) * dt;
        printf("row %.17g %.17g %.17g %.17g %.17g %.17g %.17g %d\n", t, p[0], p[1], v[0],
               v[1], f[0], f[1], its + its1);
    }
    /* The line's fairlead (its last node) is where the body is. */
    double pos[3], next[3];
    unsigned int node = 0;
    rc = chain_get_line_node_pos(sys, 1, node, pos);
    while (rc == CHAIN_OK && chain_get_line_node_pos(sys, 1, node + 1, next) == CHAIN_OK) {
        memcpy(pos, next, sizeof pos);
        node++;
    }
    if (rc != CHAIN_OK || node == 0) {
        fprintf(stderr, "chain_get_line_node_pos: %d: %s\n", rc, chain_last_error());
        return 1;
    }
    printf("fairlead %.17g %.17g %.17g\n", pos[0], pos[1], pos[2]);
    printf("calls %ld\n", calls);
    return chain_close(sys) == CHAIN_OK ? 0 : 1;
}

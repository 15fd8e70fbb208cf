/* A host of the C ABI, built and run by chain_capi/tests/moordyn_host.rs: creates the
 * system of the MoorDyn file argv[1], starts it with its coupled points where the file puts
 * them (argv[2..]: x y z of each, as the file gives them) with the heave's velocity, heaves every coupled point by
 * 2 sin(0.6 t) m for 200 steps of 0.05 s with the quintic path (chain_step_acc), and prints
 * "step t fx fy fz ..." (the force on each point) after each step. After step 100 it saves
 * the state; at the end it restores it and prints the last 100 steps again as "again ...".
 * It also prints "node L K x y z" for the nodes 0 and NumSegs of line 1 at the end. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "chain.h"

#define MAX_DOF 30

static void heave(const double *x0, unsigned int n, double t, double *x, double *xd, double *xdd) {
    for (unsigned int i = 0; i < n; i++) {
        x[i] = x0[i];
        xd[i] = 0.0;
        xdd[i] = 0.0;
    }
    for (unsigned int i = 2; i < n; i += 3) {
        x[i] = x0[i] + 2.0 * sin(0.6 * t);
        xd[i] = 1.2 * cos(0.6 * t);
        xdd[i] = -0.72 * sin(0.6 * t);
    }
}

static int run(ChainSystem *sys, const double *x0, unsigned int n, double t, int from, int to,
               const char *tag) {
    double x[MAX_DOF], xd[MAX_DOF], xdd[MAX_DOF], f[MAX_DOF], dt = 0.05;
    for (int k = from; k < to; k++) {
        heave(x0, n, t + dt, x, xd, xdd);
        int rc = chain_step_acc(sys, x, xd, xdd, f, &t, &dt);
        if (rc != CHAIN_OK) {
            fprintf(stderr, "chain_step_acc at t = %g: %d: %s\n", t, rc, chain_last_error());
            return 1;
        }
        printf("%s %.17g", tag, t);
        for (unsigned int i = 0; i < n; i++) printf(" %.17g", f[i]);
        printf("\n");
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: moordyn_host FILE X Y Z [X Y Z ...]\n");
        return 2;
    }
    ChainSystem *sys = chain_create(argv[1]);
    if (sys == NULL) {
        fprintf(stderr, "chain_create: %s\n", chain_last_error());
        return 1;
    }
    unsigned int n = 0;
    if (chain_ncoupled_dof(sys, &n) != CHAIN_OK || n == 0 || n > MAX_DOF ||
        (int)n != argc - 2) {
        fprintf(stderr, "%u coupled dof for %d coordinates given\n", n, argc - 2);
        return 1;
    }
    double x0[MAX_DOF], x[MAX_DOF], xd0[MAX_DOF], xdd[MAX_DOF];
    for (unsigned int i = 0; i < n; i++) x0[i] = atof(argv[2 + i]);
    /* The start: the points where the file puts them, moving as the heave starts. */
    heave(x0, n, 0.0, x, xd0, xdd);
    if (chain_init(sys, x, xd0) != CHAIN_OK) {
        fprintf(stderr, "chain_init: %s\n", chain_last_error());
        return 1;
    }
    if (run(sys, x0, n, 0.0, 0, 100, "step")) return 1;
    size_t size = 0;
    if (chain_serialize(sys, &size, NULL) != CHAIN_OK) return 1;
    unsigned char *saved = malloc(size);
    if (saved == NULL || chain_serialize(sys, &size, saved) != CHAIN_OK) return 1;
    if (run(sys, x0, n, 5.0, 100, 200, "step")) return 1;
    double pos[3];
    for (unsigned int k = 0; k < 2; k++) {
        /* Line 1's end A, then a node past its end (refused), then its end B. */
        unsigned int node = k == 0 ? 0 : 100000;
        int rc = chain_get_line_node_pos(sys, 1, node, pos);
        if (k == 1) {
            if (rc != CHAIN_ERR_ARGUMENT) {
                fprintf(stderr, "node %u gave %d\n", node, rc);
                return 1;
            }
        } else if (rc != CHAIN_OK) {
            return 1;
        } else {
            printf("node 1 %u %.17g %.17g %.17g\n", node, pos[0], pos[1], pos[2]);
        }
    }
    if (chain_deserialize(sys, saved, size) != CHAIN_OK) {
        fprintf(stderr, "chain_deserialize: %s\n", chain_last_error());
        return 1;
    }
    if (run(sys, x0, n, 5.0, 100, 200, "again")) return 1;
    free(saved);
    return chain_close(sys) == CHAIN_OK ? 0 : 1;
}

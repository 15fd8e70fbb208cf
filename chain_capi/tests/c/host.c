/* A host of the C ABI, built and run by chain_capi/tests/c_host.rs: drives the coupled end
 * of the scene file argv[1] along a cubic path in time for 40 steps of 0.05 s, prints
 * "step t fx fy fz" for each, saves the state after step 20, restores it and prints the
 * last 20 steps again as "again t fx fy fz", and checks the error codes of bad calls. */
#include <stdio.h>
#include <string.h>
#include <stdlib.h>
#include "chain.h"

static void motion(double t, double x[3], double xd[3]) {
    x[0] = 30.0 + 0.3 * t * t - 0.05 * t * t * t;
    x[1] = 0.0;
    x[2] = 20.0 - 0.2 * t * t;
    xd[0] = 0.6 * t - 0.15 * t * t;
    xd[1] = 0.0;
    xd[2] = -0.4 * t;
}

#define CHECK(call, expected)                                                          \
    do {                                                                               \
        int rc_ = (call);                                                              \
        if (rc_ != (expected)) {                                                       \
            fprintf(stderr, "%s gave %d, expected %d: %s\n", #call, rc_, (expected),   \
                    chain_last_error());                                               \
            return 1;                                                                  \
        }                                                                              \
    } while (0)

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: host SCENE\n");
        return 2;
    }
    if (chain_create("/nonexistent/scene.toml") != NULL || strlen(chain_last_error()) == 0) {
        fprintf(stderr, "a missing file must give NULL and a message\n");
        return 1;
    }
    ChainSystem *sys = chain_create(argv[1]);
    if (sys == NULL) {
        fprintf(stderr, "chain_create: %s\n", chain_last_error());
        return 1;
    }
    unsigned int n = 0;
    CHECK(chain_ncoupled_dof(sys, &n), CHAIN_OK);
    if (n != 3) {
        fprintf(stderr, "%u coupled dof, expected 3\n", n);
        return 1;
    }
    double x[3], xd[3], f[3], t = 0.0, dt = 0.05;
    motion(0.0, x, xd);
    CHECK(chain_step(sys, x, xd, f, &t, &dt), CHAIN_ERR_NOT_INITIALISED);
    CHECK(chain_init(sys, x, xd), CHAIN_OK);
    CHECK(chain_step(sys, NULL, xd, f, &t, &dt), CHAIN_ERR_ARGUMENT);
    double bad = -1.0;
    CHECK(chain_step(sys, x, xd, f, &t, &bad), CHAIN_ERR_ARGUMENT);
    double far[3] = {90.0, 0.0, 20.0};
    CHECK(chain_step(sys, far, xd, f, &t, &dt), CHAIN_ERR_BEYOND_REACH);
    if (t != 0.0) {
        fprintf(stderr, "a failed step moved t to %g\n", t);
        return 1;
    }
    unsigned char *saved = NULL;
    size_t size = 0;
    double t_saved = 0.0;
    for (int i = 0; i < 40; i++) {
        motion(t + dt, x, xd);
        CHECK(chain_step(sys, x, xd, f, &t, &dt), CHAIN_OK);
        printf("step %.17g %.17g %.17g %.17g\n", t, f[0], f[1], f[2]);
        if (i == 19) {
            CHECK(chain_serialize(sys, &size, NULL), CHAIN_OK);
            saved = malloc(size);
            CHECK(chain_serialize(sys, &size, saved), CHAIN_OK);
            t_saved = t;
        }
    }
    double fh, fv, ah, av;
    int lines = 1;
    CHECK(chain_get_fast_tens(sys, &lines, &fh, &fv, &ah, &av), CHAIN_OK);
    printf("tens %.17g %.17g %.17g %.17g\n", fh, fv, ah, av);
    double pos[3];
    CHECK(chain_get_line_node_pos(sys, 1, 10, pos), CHAIN_OK);
    printf("fairlead %.17g %.17g %.17g\n", pos[0], pos[1], pos[2]);
    CHECK(chain_get_line_node_pos(sys, 1, 11, pos), CHAIN_ERR_ARGUMENT);
    CHECK(chain_deserialize(sys, saved, size / 2), CHAIN_ERR_STATE);
    CHECK(chain_deserialize(sys, saved, size), CHAIN_OK);
    t = t_saved;
    for (int i = 20; i < 40; i++) {
        motion(t + dt, x, xd);
        CHECK(chain_step(sys, x, xd, f, &t, &dt), CHAIN_OK);
        printf("again %.17g %.17g %.17g %.17g\n", t, f[0], f[1], f[2]);
    }
    free(saved);
    CHECK(chain_close(sys), CHAIN_OK);
    CHECK(chain_close(NULL), CHAIN_OK);
    return 0;
}

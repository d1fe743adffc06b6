/* The generated C in a program of its own: FK of the joint angles given on the
   command line, then every IK solution of that pose and the one nearest the
   angles.  Build with the Makefile beside this file. */
#include <stdio.h>
#include <stdlib.h>
#include "staubli_tx60.h"

int main(int argc, char **argv) {
    double q[STAUBLI_TX60_N_JOINTS] = {0}, pose[7], near[STAUBLI_TX60_N_JOINTS];
    double sol[STAUBLI_TX60_MAX_SOLUTIONS][STAUBLI_TX60_N_JOINTS];
    int flags[STAUBLI_TX60_MAX_SOLUTIONS], i, j, n;
    for (i = 0; i < STAUBLI_TX60_N_JOINTS && i + 1 < argc; i++) q[i] = strtod(argv[i + 1], NULL);
    staubli_tx60_fk(q, pose);
    n = staubli_tx60_ik(pose, sol, flags);
    for (i = 0; i < n; i++) {
        printf("solution %d flags %d:", i, flags[i]);
        for (j = 0; j < STAUBLI_TX60_N_JOINTS; j++) printf(" %.17g", sol[i][j]);
        printf("\n");
    }
    if (staubli_tx60_ik_nearest(pose, q, near) < 0) return 1;
    printf("nearest:");
    for (j = 0; j < STAUBLI_TX60_N_JOINTS; j++) printf(" %.17g", near[j]);
    printf("\n");
    return n > 0 ? 0 : 1;
}

/* The generated C in a program of its own: FK of the joint angles given on the
   command line, every IK solution of that pose, and the one nearest the angles.
   Build with the Makefile beside this file: make && ./tx60_ik 0.1 -0.4 1.2 0.3 0.7 -0.2 */
#include <stdio.h>
#include <stdlib.h>
#include "staubli_tx60.h"
#define N STAUBLI_TX60_N_JOINTS

static void print(const char *label, const double q[N]) {
    printf("%s", label);
    for (int j = 0; j < N; j++) printf(" %.17g", q[j]);
    printf("\n");
}

int main(int argc, char **argv) {
    double q[N] = {0}, pose[7], sol[STAUBLI_TX60_MAX_SOLUTIONS][N], near[N];
    int flags[STAUBLI_TX60_MAX_SOLUTIONS];
    for (int i = 0; i < N && i + 1 < argc; i++) q[i] = strtod(argv[i + 1], NULL);
    staubli_tx60_fk(q, pose);                        /* default formulation: dualquat */
    int n = staubli_tx60_ik(pose, sol, flags);       /* all solutions, packed first */
    for (int i = 0; i < n; i++) { printf("solution %d flags %d:", i, flags[i]); print("", sol[i]); }
    if (n < 1 || staubli_tx60_ik_nearest(pose, q, near) < 0) return 1;
    print("nearest:", near);
    return 0;
}

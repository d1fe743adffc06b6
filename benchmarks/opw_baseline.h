/* The OPW baseline of `derive bench` (see opw_baseline.c). */
#ifndef DERIVE_OPW_BASELINE_H
#define DERIVE_OPW_BASELINE_H
void opw_ik(const double prm[7], const double pose[7], double q[8][6]);
#endif

/*
 * A baseline for `derive bench`: the closed-form IK of ortho-parallel arms
 * with a spherical wrist (OPW; Brandstötter, Angerer, Hofbaur, "An analytical
 * solution of the inverse kinematics problem of industrial serial manipulators
 * with an ortho-parallel basis and a spherical wrist", 2014), written here in
 * C99 from the paper's equations, so that derive's generated IK can be timed
 * side by side with the algorithm of opw_kinematics on the same machine and
 * compiler. Same call structure as opw_kinematics' inverse(): 8 solutions,
 * transcendental calls as in the paper (atan2, acos, sin, cos, sqrt).
 * Parameters: a1, a2, b, c1, c2, c3, c4; offsets and sign corrections zero.
 */
#include <math.h>

#define OPW_PI 3.14159265358979323846

#include "opw_baseline.h"

static void quat_to_rot(const double p[7], double R[3][3])
{
    const double w = p[3], x = p[4], y = p[5], z = p[6];
    R[0][0] = 1 - 2 * (y * y + z * z); R[0][1] = 2 * (x * y - w * z); R[0][2] = 2 * (x * z + w * y);
    R[1][0] = 2 * (x * y + w * z); R[1][1] = 1 - 2 * (x * x + z * z); R[1][2] = 2 * (y * z - w * x);
    R[2][0] = 2 * (x * z - w * y); R[2][1] = 2 * (y * z + w * x); R[2][2] = 1 - 2 * (x * x + y * y);
}

void opw_ik(const double prm[7], const double pose[7], double q[8][6])
{
    const double a1 = prm[0], a2 = prm[1], b = prm[2], c1 = prm[3], c2 = prm[4], c3 = prm[5], c4 = prm[6];
    double R[3][3];
    quat_to_rot(pose, R);
    const double cx = pose[0] - c4 * R[0][2], cy = pose[1] - c4 * R[1][2], cz = pose[2] - c4 * R[2][2];
    const double nx1 = sqrt(cx * cx + cy * cy - b * b) - a1;
    const double tmp1 = atan2(cy, cx), tmp2 = atan2(b, nx1 + a1);
    const double t1_i = tmp1 - tmp2, t1_ii = tmp1 + tmp2 - OPW_PI;
    const double tmp3 = cz - c1;
    const double s1_2 = nx1 * nx1 + tmp3 * tmp3;
    const double tmp4 = nx1 + 2.0 * a1;
    const double s2_2 = tmp4 * tmp4 + tmp3 * tmp3;
    const double kappa_2 = a2 * a2 + c3 * c3;
    const double c2_2 = c2 * c2;
    const double tmp5 = s1_2 + c2_2 - kappa_2;
    const double s1 = sqrt(s1_2), s2 = sqrt(s2_2);
    const double tmp13 = acos(tmp5 / (2.0 * s1 * c2)), tmp14 = atan2(nx1, cz - c1);
    const double t2_i = -tmp13 + tmp14, t2_ii = tmp13 + tmp14;
    const double tmp6 = s2_2 + c2_2 - kappa_2;
    const double tmp15 = acos(tmp6 / (2.0 * s2 * c2)), tmp16 = atan2(nx1 + 2.0 * a1, cz - c1);
    const double t2_iii = -tmp15 - tmp16, t2_iv = tmp15 - tmp16;
    const double tmp7 = s1_2 - c2_2 - kappa_2, tmp8 = s2_2 - c2_2 - kappa_2;
    const double tmp9 = 2.0 * c2 * sqrt(kappa_2), tmp10 = atan2(a2, c3);
    const double tmp11 = acos(tmp7 / tmp9), tmp12 = acos(tmp8 / tmp9);
    const double t3_i = tmp11 - tmp10, t3_ii = -tmp11 - tmp10;
    const double t3_iii = tmp12 - tmp10, t3_iv = -tmp12 - tmp10;
    const double arm[4][3] = {{t1_i, t2_i, t3_i}, {t1_i, t2_ii, t3_ii},
                              {t1_ii, t2_iii, t3_iii}, {t1_ii, t2_iv, t3_iv}};
    for (int k = 0; k < 4; ++k) {
        const double th1 = arm[k][0], th23 = arm[k][1] + arm[k][2];
        const double sn1 = sin(th1), cs1 = cos(th1), s23 = sin(th23), c23 = cos(th23);
        const double m = R[0][2] * s23 * cs1 + R[1][2] * s23 * sn1 + R[2][2] * c23;
        const double t5 = atan2(sqrt(1.0 - m * m), m);
        const double t4 = atan2(R[1][2] * cs1 - R[0][2] * sn1,
                                R[0][2] * c23 * cs1 + R[1][2] * c23 * sn1 - R[2][2] * s23);
        const double t6 = atan2(R[0][1] * s23 * cs1 + R[1][1] * s23 * sn1 + R[2][1] * c23,
                                -R[0][0] * s23 * cs1 - R[1][0] * s23 * sn1 - R[2][0] * c23);
        const double t4p = atan2(-(R[1][2] * cs1 - R[0][2] * sn1),
                                 -(R[0][2] * c23 * cs1 + R[1][2] * c23 * sn1 - R[2][2] * s23));
        const double t6p = atan2(-(R[0][1] * s23 * cs1 + R[1][1] * s23 * sn1 + R[2][1] * c23),
                                 R[0][0] * s23 * cs1 + R[1][0] * s23 * sn1 + R[2][0] * c23);
        double *a = q[k], *f = q[k + 4];
        a[0] = th1; a[1] = arm[k][1]; a[2] = arm[k][2]; a[3] = t4; a[4] = t5; a[5] = t6;
        f[0] = th1; f[1] = arm[k][1]; f[2] = arm[k][2]; f[3] = t4p; f[4] = -t5; f[5] = t6p;
    }
}

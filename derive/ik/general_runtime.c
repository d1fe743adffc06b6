/* Run time of the general 6R IK in C99 (families/general_6r.py), the C twin of
 * general_runtime.py: the emitter (emit.py, templates/c/source.c.j2) carries this
 * file verbatim into the arm's generated <name>.c before the arm's constants and
 * the generated fill program; every function is static, nothing is allocated, no
 * variable outlives a call (fixed sizes: the largest lift, 24 x 16, projected to
 * 16 x 16, companion 32 x 32).  Dependency-free numerics: Householder QR (the left
 * null space of Q8, the least squares for theta1, theta2, condition estimates),
 * LU with partial pivoting, balancing + Hessenberg reduction + Francis
 * double-shift QR (eigenvalues), inverse iteration (the eigenvectors of the real
 * eigenvalues), one-sided Jacobi SVD (pinv of an ill-conditioned Newton Jacobian).
 * The steps, tolerances and rules are general_runtime.py's (candidates_batch,
 * solve_batch), with these differences, all of them numerical:
 * - the null-space basis is another orthonormal basis of the same space (for the
 *   Macaulay lift another projected pencil: the same true eigenvalues, other
 *   spurious ones, which the rank test drops);
 * - the condition numbers that pick the pencil are estimates (dgr_extremes);
 * - the rank test of the Macaulay lift at a real eigenvalue x is the residual
 *   |M(x) z| <= RANK_TOL |M(x)|_F |z| of the eigenvector z instead of the ratio
 *   of the extreme singular values of M(x);
 * - the eigenvalues come in the QR iteration's order, so the solutions do too;
 * - the Newton step solves J dq = e by LU, by pinv (SVD) only when a pivot is
 *   below 1e-10 times the largest. */

#define DGR_MAX_N 32   /* companion size (2 x 16) */
#define DGR_MAX_ROWS 24
#define DGR_MAX_COLS 16
#define DGR_REAL_TOL 1e-5
#define DGR_RANK_TOL 1e-6
#define DGR_MERGE_TOL 1e-6
#define DGR_CLUSTER_TOL 1e-6
#define DGR_ALTERNATE_TOL 1e-4
#define DGR_NEWTON_STEPS 8
#define DGR_PI 3.141592653589793
#define DGR_TWO_PI 6.283185307179586

/* the constants of one arm (general_runtime.py's C mapping) */
struct dgr_arm {
    const double *P0;    /* 14 x 9 x 3 */
    const int *perm;     /* 378: arranged A[i] = P[perm[i]] (general_runtime._arrange_index) */
    const double *K;     /* 6 x 3 axes */
    const double *pts;   /* 6 x 3 points */
    const double *M;     /* 4 x 4 home */
    const double *W;     /* 16 x 24 projection (macaulay) or 0 */
    double scale;
    int var;             /* 3, 4 or 5 */
    int macaulay;        /* 0: lift "x" (12 x 12), 1: "macaulay" (24 x 16 projected) */
    double pose_tol, singular_tol, duplicate_tol;
    int n_alt;                /* the alternate variables (0, 1 or 2), best first */
    const int *alt_perm[2];   /* their arrangements (perm of each) */
    int alt_var[2];
};

/* ops: not counted (hand-written numerics: loops, run-time dependent) */
static double dgr_remainder(double a, double b)
{
    double m = fmod(a, b);
    if (m != 0.0) {
        if ((b < 0.0) != (m < 0.0)) {
            m += b;
        }
    } else {
        m = copysign(0.0, b);
    }
    return m;
}

/* ops: not counted */
static double dgr_wrap(double a)
{
    return dgr_remainder(a + DGR_PI, DGR_TWO_PI) - DGR_PI;
}

#ifdef DGR_FALLBACK
/* Whether the n polished closed-form solutions q[][6] of a near-ideal arm, with
 * their flags (bit 0 exact) and near (nonzero: one of them has sigma_min(J) at or
 * below the fallback's threshold), cannot be trusted: general_runtime.untrusted
 * for one pose (a near-singular solution, two exact solutions within tol rad in
 * every joint mod 2 pi, an odd number of exact solutions or none; without pairs, an
 * SP6 program's, near only); the pose is then solved by dgr_solve.
 * ops: not counted (loops) */
static int dgr_untrusted(int n, double q[][6], const int flags[], int near, double tol, int pairs)
{
    int count = 0;
    if (near || !pairs) {
        return near != 0;
    }
    for (int i = 0; i < n; i++) {
        if (!(flags[i] & 1)) {
            continue;
        }
        count++;
        for (int j = 0; j < i; j++) {
            double d = 0.0;
            if (!(flags[j] & 1)) {
                continue;
            }
            for (int k = 0; k < 6; k++) {
                double e = fabs(dgr_wrap(q[i][k] - q[j][k]));
                d = e > d ? e : d;
            }
            if (d <= tol) {
                return 1;
            }
        }
    }
    return count % 2 == 1 || count == 0;
}
#endif

/* Householder QR of A (m x n, row major, m >= n) in place: R in the upper
 * triangle, the reflectors v_k (v_k[k] = 1 implied) below it, beta[k].
 * ops: not counted */
static void dgr_qr(int m, int n, double *A, double *beta)
{
    for (int k = 0; k < n; k++) {
        double norm = 0.0;
        for (int i = k; i < m; i++) {
            norm += A[i * n + k] * A[i * n + k];
        }
        norm = sqrt(norm);
        if (norm == 0.0) {
            beta[k] = 0.0;
            continue;
        }
        double a = A[k * n + k];
        double alpha = a > 0.0 ? -norm : norm;
        double v0 = a - alpha;
        for (int i = k + 1; i < m; i++) {
            A[i * n + k] /= v0;
        }
        beta[k] = -v0 / alpha;
        A[k * n + k] = alpha;
        for (int j = k + 1; j < n; j++) {
            double s = A[k * n + j];
            for (int i = k + 1; i < m; i++) {
                s += A[i * n + k] * A[i * n + j];
            }
            s *= beta[k];
            A[k * n + j] -= s;
            for (int i = k + 1; i < m; i++) {
                A[i * n + j] -= s * A[i * n + k];
            }
        }
    }
}

/* x (m) <- H_k x for reflector k of dgr_qr's output.  ops: not counted */
static void dgr_reflect(int m, int n, const double *A, const double *beta, int k, double *x)
{
    double s = x[k];
    for (int i = k + 1; i < m; i++) {
        s += A[i * n + k] * x[i];
    }
    s *= beta[k];
    x[k] -= s;
    for (int i = k + 1; i < m; i++) {
        x[i] -= s * A[i * n + k];
    }
}

/* One-sided Jacobi SVD of A (m x n, row major, m >= n, n <= DGR_MAX_COLS): the
 * singular values s (n, unsorted); with U != 0, A is overwritten by U S (columns)
 * and V (n x n row major) is written.  Returns 0, or -1 for a non-finite A.
 * ops: not counted */
static int dgr_svd(int m, int n, double *A, double *s, double *V)
{
    for (int i = 0; i < m * n; i++) {
        if (!(fabs(A[i]) < HUGE_VAL)) {
            return -1;
        }
    }
    if (V) {
        for (int i = 0; i < n * n; i++) {
            V[i] = (i / n == i % n) ? 1.0 : 0.0;
        }
    }
    for (int sweep = 0; sweep < 60; sweep++) {
        int rotated = 0;
        for (int p = 0; p < n - 1; p++) {
            for (int q = p + 1; q < n; q++) {
                double a = 0.0, b = 0.0, c = 0.0;
                for (int i = 0; i < m; i++) {
                    double x = A[i * n + p], y = A[i * n + q];
                    a += x * x;
                    b += y * y;
                    c += x * y;
                }
                if (c == 0.0 || fabs(c) <= 1e-15 * sqrt(a * b)) {
                    continue;
                }
                rotated = 1;
                double zeta = (b - a) / (2.0 * c);
                double t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double cs = 1.0 / sqrt(1.0 + t * t), sn = cs * t;
                for (int i = 0; i < m; i++) {
                    double x = A[i * n + p], y = A[i * n + q];
                    A[i * n + p] = cs * x - sn * y;
                    A[i * n + q] = sn * x + cs * y;
                }
                if (V) {
                    for (int i = 0; i < n; i++) {
                        double x = V[i * n + p], y = V[i * n + q];
                        V[i * n + p] = cs * x - sn * y;
                        V[i * n + q] = sn * x + cs * y;
                    }
                }
            }
        }
        if (!rotated) {
            break;
        }
    }
    for (int j = 0; j < n; j++) {
        double a = 0.0;
        for (int i = 0; i < m; i++) {
            a += A[i * n + j] * A[i * n + j];
        }
        s[j] = sqrt(a);
    }
    return 0;
}

/* Estimates of the smallest and largest singular value of A (m x n row major,
 * m >= n, destroyed): Householder QR, then on R (the same singular values)
 * steps of inverse iteration on R^T R (lo; 0 for a zero diagonal entry of R)
 * and as many of power iteration (hi).  Returns 0, or -1 for a non-finite A.
 * ops: not counted */
static int dgr_extremes(int m, int n, double *A, int steps, double *lo, double *hi)
{
    double beta[DGR_MAX_COLS], x[DGR_MAX_COLS], y[DGR_MAX_COLS];
    for (int i = 0; i < m * n; i++) {
        if (!(fabs(A[i]) < HUGE_VAL)) {
            return -1;
        }
    }
    dgr_qr(m, n, A, beta);
    int zero = 0;
    for (int i = 0; i < n; i++) {
        zero = zero || A[i * n + i] == 0.0;
        x[i] = 1.0 + 0.1 * i;
    }
    double h = 0.0, l = 0.0;
    for (int it = 0; it < steps; it++) {  /* power: x <- R^T R x */
        double nx = 0.0, ny = 0.0;
        for (int i = 0; i < n; i++) {
            double v = 0.0;
            for (int j = i; j < n; j++) {
                v += A[i * n + j] * x[j];
            }
            y[i] = v;
        }
        for (int j = 0; j < n; j++) {
            double v = 0.0;
            for (int i = 0; i <= j; i++) {
                v += A[i * n + j] * y[i];
            }
            nx += x[j] * x[j];
            ny += v * v;
            x[j] = v;
        }
        h = sqrt(sqrt(ny / nx));
        double sc = 1.0 / sqrt(ny);
        for (int j = 0; j < n; j++) {
            x[j] *= sc;
        }
    }
    if (!zero) {
        for (int i = 0; i < n; i++) {
            x[i] = 1.0 + 0.1 * i;
        }
        for (int it = 0; it < steps; it++) {  /* inverse: x <- R^-1 R^-T x */
            double nx = 0.0, ny = 0.0;
            for (int j = 0; j < n; j++) {
                nx += x[j] * x[j];
                double v = x[j];
                for (int i = 0; i < j; i++) {
                    v -= A[i * n + j] * x[i];
                }
                x[j] = v / A[j * n + j];
            }
            for (int i = n - 1; i >= 0; i--) {
                double v = x[i];
                for (int j = i + 1; j < n; j++) {
                    v -= A[i * n + j] * x[j];
                }
                x[i] = v / A[i * n + i];
                ny += x[i] * x[i];
            }
            if (!(ny < HUGE_VAL)) {
                l = HUGE_VAL;
                break;
            }
            l = sqrt(sqrt(nx / ny));
            double sc = 1.0 / sqrt(ny);
            for (int j = 0; j < n; j++) {
                x[j] *= sc;
            }
        }
        if (!(l < HUGE_VAL)) {
            l = 0.0;
        }
    }
    *lo = l;
    *hi = h;
    return 0;
}

/* largest / smallest singular value of A (m x n, destroyed), as dgr_extremes
 * estimates them in 8 steps; HUGE_VAL for a singular or non-finite A (np.linalg.cond with
 * its inf/nan as inf).  ops: not counted */
static double dgr_cond(int m, int n, double *A)
{
    double lo, hi;
    if (dgr_extremes(m, n, A, 8, &lo, &hi) != 0 || !(lo > 0.0)) {
        return HUGE_VAL;
    }
    double c = hi / lo;
    return c < HUGE_VAL ? c : HUGE_VAL;
}

/* LU with partial pivoting of A (n x n) in place; a zero pivot is replaced by
 * tiny (inverse iteration on a singular matrix).  Returns the sign of the
 * permutation (0 for a zero pivot when tiny is 0).  ops: not counted */
static int dgr_lu(int n, double *A, int *piv, double tiny)
{
    int sign = 1;
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++) {
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) {
                p = i;
            }
        }
        piv[k] = p;
        if (p != k) {
            sign = -sign;
            for (int j = 0; j < n; j++) {
                double t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
        }
        if (A[k * n + k] == 0.0) {
            if (tiny == 0.0) {
                return 0;
            }
            A[k * n + k] = tiny;
        }
        for (int i = k + 1; i < n; i++) {
            double f = A[i * n + k] / A[k * n + k];
            A[i * n + k] = f;
            for (int j = k + 1; j < n; j++) {
                A[i * n + j] -= f * A[k * n + j];
            }
        }
    }
    return sign;
}

/* x <- A^-1 x with dgr_lu's factors.  ops: not counted */
static void dgr_lu_solve(int n, const double *A, const int *piv, double *x)
{
    for (int k = 0; k < n; k++) {  /* the row swaps (applied to the whole rows of the factors) first */
        if (piv[k] != k) {
            double t = x[k];
            x[k] = x[piv[k]];
            x[piv[k]] = t;
        }
    }
    for (int k = 0; k < n; k++) {
        for (int i = k + 1; i < n; i++) {
            x[i] -= A[i * n + k] * x[k];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = x[i];
        for (int j = i + 1; j < n; j++) {
            s -= A[i * n + j] * x[j];
        }
        x[i] = s / A[i * n + i];
    }
}

/* The eigenvalues wr + i wi of A (n x n row major, destroyed): balancing by powers
 * of 2, Hessenberg reduction by stabilised elimination, Francis double-shift QR.
 * Returns 0, or -1 (no convergence in 30 iterations for one eigenvalue, or a
 * non-finite A).  ops: not counted */
static int dgr_eig(int n, double *A, double *wr, double *wi)
{
#define DGR_A(i, j) A[((i) - 1) * n + (j) - 1]
    for (int i = 0; i < n * n; i++) {
        if (!(fabs(A[i]) < HUGE_VAL)) {
            return -1;
        }
    }
    /* balancing */
    for (int round = 0, last = 0; !last && round < 100; round++) {
        last = 1;
        for (int i = 1; i <= n; i++) {
            double r = 0.0, c = 0.0;
            for (int j = 1; j <= n; j++) {
                if (j != i) {
                    c += fabs(DGR_A(j, i));
                    r += fabs(DGR_A(i, j));
                }
            }
            if (c != 0.0 && r != 0.0) {
                double g = r / 2.0, f = 1.0, s = c + r;
                while (c < g) {
                    f *= 2.0;
                    c *= 4.0;
                }
                g = r * 2.0;
                while (c > g) {
                    f /= 2.0;
                    c /= 4.0;
                }
                if ((c + r) / f < 0.95 * s) {
                    last = 0;
                    g = 1.0 / f;
                    for (int j = 1; j <= n; j++) {
                        DGR_A(i, j) *= g;
                    }
                    for (int j = 1; j <= n; j++) {
                        DGR_A(j, i) *= f;
                    }
                }
            }
        }
    }
    /* Hessenberg */
    for (int m = 2; m < n; m++) {
        double x = 0.0;
        int i = m;
        for (int j = m; j <= n; j++) {
            if (fabs(DGR_A(j, m - 1)) > fabs(x)) {
                x = DGR_A(j, m - 1);
                i = j;
            }
        }
        if (i != m) {
            for (int j = m - 1; j <= n; j++) {
                double t = DGR_A(i, j);
                DGR_A(i, j) = DGR_A(m, j);
                DGR_A(m, j) = t;
            }
            for (int j = 1; j <= n; j++) {
                double t = DGR_A(j, i);
                DGR_A(j, i) = DGR_A(j, m);
                DGR_A(j, m) = t;
            }
        }
        if (x != 0.0) {
            for (i = m + 1; i <= n; i++) {
                double y = DGR_A(i, m - 1);
                if (y != 0.0) {
                    y /= x;
                    DGR_A(i, m - 1) = y;
                    for (int j = m; j <= n; j++) {
                        DGR_A(i, j) -= y * DGR_A(m, j);
                    }
                    for (int j = 1; j <= n; j++) {
                        DGR_A(j, m) += y * DGR_A(j, i);
                    }
                }
            }
        }
    }
    for (int i = 3; i <= n; i++) {
        for (int j = 1; j < i - 1; j++) {
            DGR_A(i, j) = 0.0;
        }
    }
    /* shifted QR */
    double anorm = 0.0;
    for (int i = 1; i <= n; i++) {
        for (int j = (i > 1 ? i - 1 : 1); j <= n; j++) {
            anorm += fabs(DGR_A(i, j));
        }
    }
    int nn = n, l = 1;
    double t = 0.0;
    while (nn >= 1) {
        int its = 0;
        do {
            for (l = nn; l >= 2; l--) {
                double s = fabs(DGR_A(l - 1, l - 1)) + fabs(DGR_A(l, l));
                if (s == 0.0) {
                    s = anorm;
                }
                if (fabs(DGR_A(l, l - 1)) + s == s) {
                    DGR_A(l, l - 1) = 0.0;
                    break;
                }
            }
            double x = DGR_A(nn, nn);
            if (l == nn) {
                wr[nn - 1] = x + t;
                wi[nn - 1] = 0.0;
                nn--;
            } else {
                double y = DGR_A(nn - 1, nn - 1);
                double w = DGR_A(nn, nn - 1) * DGR_A(nn - 1, nn);
                if (l == nn - 1) {
                    double p = 0.5 * (y - x);
                    double q = p * p + w;
                    double z = sqrt(fabs(q));
                    x += t;
                    if (q >= 0.0) {
                        z = p + (p >= 0.0 ? fabs(z) : -fabs(z));
                        wr[nn - 2] = wr[nn - 1] = x + z;
                        if (z != 0.0) {
                            wr[nn - 1] = x - w / z;
                        }
                        wi[nn - 2] = wi[nn - 1] = 0.0;
                    } else {
                        wr[nn - 2] = wr[nn - 1] = x + p;
                        wi[nn - 2] = -z;
                        wi[nn - 1] = z;
                    }
                    nn -= 2;
                } else {
                    int m;
                    double p = 0.0, q = 0.0, r = 0.0, z;
                    if (its == 30) {
                        return -1;
                    }
                    if (its == 10 || its == 20) {
                        t += x;
                        for (int i = 1; i <= nn; i++) {
                            DGR_A(i, i) -= x;
                        }
                        double s = fabs(DGR_A(nn, nn - 1)) + fabs(DGR_A(nn - 1, nn - 2));
                        y = x = 0.75 * s;
                        w = -0.4375 * s * s;
                    }
                    ++its;
                    for (m = nn - 2; m >= l; m--) {
                        z = DGR_A(m, m);
                        r = x - z;
                        double s = y - z;
                        p = (r * s - w) / DGR_A(m + 1, m) + DGR_A(m, m + 1);
                        q = DGR_A(m + 1, m + 1) - z - r - s;
                        r = DGR_A(m + 2, m + 1);
                        s = fabs(p) + fabs(q) + fabs(r);
                        p /= s;
                        q /= s;
                        r /= s;
                        if (m == l) {
                            break;
                        }
                        double u = fabs(DGR_A(m, m - 1)) * (fabs(q) + fabs(r));
                        double v = fabs(p) * (fabs(DGR_A(m - 1, m - 1)) + fabs(z) + fabs(DGR_A(m + 1, m + 1)));
                        if (u + v == v) {
                            break;
                        }
                    }
                    for (int i = m + 2; i <= nn; i++) {
                        DGR_A(i, i - 2) = 0.0;
                        if (i != m + 2) {
                            DGR_A(i, i - 3) = 0.0;
                        }
                    }
                    for (int k = m; k <= nn - 1; k++) {
                        if (k != m) {
                            p = DGR_A(k, k - 1);
                            q = DGR_A(k + 1, k - 1);
                            r = 0.0;
                            if (k != nn - 1) {
                                r = DGR_A(k + 2, k - 1);
                            }
                            if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        double s = sqrt(p * p + q * q + r * r);
                        s = p >= 0.0 ? s : -s;
                        if (s != 0.0) {
                            if (k == m) {
                                if (l != m) {
                                    DGR_A(k, k - 1) = -DGR_A(k, k - 1);
                                }
                            } else {
                                DGR_A(k, k - 1) = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for (int j = k; j <= nn; j++) {
                                p = DGR_A(k, j) + q * DGR_A(k + 1, j);
                                if (k != nn - 1) {
                                    p += r * DGR_A(k + 2, j);
                                    DGR_A(k + 2, j) -= p * z;
                                }
                                DGR_A(k + 1, j) -= p * y;
                                DGR_A(k, j) -= p * x;
                            }
                            int mmin = nn < k + 3 ? nn : k + 3;
                            for (int i = l; i <= mmin; i++) {
                                p = x * DGR_A(i, k) + y * DGR_A(i, k + 1);
                                if (k != nn - 1) {
                                    p += z * DGR_A(i, k + 2);
                                    DGR_A(i, k + 2) -= p * r;
                                }
                                DGR_A(i, k + 1) -= p * q;
                                DGR_A(i, k) -= p;
                            }
                        }
                    }
                }
            }
        } while (nn >= 1 && l < nn - 1);
    }
    return 0;
#undef DGR_A
}

/* R(k, th) (3 x 3 row major).  ops: not counted */
static void dgr_rot(const double *k, double th, double *R)
{
    double c = cos(th), s = sin(th), v = 1.0 - c;
    R[0] = c + v * k[0] * k[0];
    R[1] = -s * k[2] + v * k[0] * k[1];
    R[2] = s * k[1] + v * k[0] * k[2];
    R[3] = s * k[2] + v * k[1] * k[0];
    R[4] = c + v * k[1] * k[1];
    R[5] = -s * k[0] + v * k[1] * k[2];
    R[6] = -s * k[1] + v * k[2] * k[0];
    R[7] = s * k[0] + v * k[2] * k[1];
    R[8] = c + v * k[2] * k[2];
}

/* C = A B (3 x 3).  ops: not counted */
static void dgr_mul3(const double *A, const double *B, double *C)
{
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

/* general_runtime.frames_batch for one q: R, t, the axes ws and points ps (6 x 3).
 * ops: not counted */
static void dgr_frames(const struct dgr_arm *arm, const double *q, double *R, double *t, double *ws, double *ps)
{
    double Ri[9], Rn[9];
    for (int i = 0; i < 9; i++) {
        R[i] = (i % 4 == 0) ? 1.0 : 0.0;
    }
    t[0] = t[1] = t[2] = 0.0;
    for (int j = 0; j < 6; j++) {
        const double *k = arm->K + 3 * j, *p = arm->pts + 3 * j;
        double d[3];
        dgr_rot(k, q[j], Ri);
        for (int i = 0; i < 3; i++) {
            ws[3 * j + i] = R[3 * i] * k[0] + R[3 * i + 1] * k[1] + R[3 * i + 2] * k[2];
            ps[3 * j + i] = R[3 * i] * p[0] + R[3 * i + 1] * p[1] + R[3 * i + 2] * p[2] + t[i];
        }
        for (int i = 0; i < 3; i++) {
            d[i] = p[i] - (Ri[3 * i] * p[0] + Ri[3 * i + 1] * p[1] + Ri[3 * i + 2] * p[2]);
        }
        for (int i = 0; i < 3; i++) {
            t[i] += R[3 * i] * d[0] + R[3 * i + 1] * d[1] + R[3 * i + 2] * d[2];
        }
        dgr_mul3(R, Ri, Rn);
        for (int i = 0; i < 9; i++) {
            R[i] = Rn[i];
        }
    }
}

/* general_runtime._pose_errors for one q; HUGE_VAL for a non-finite error.
 * TR (9), Tt (3): the target.  ops: not counted */
static double dgr_pose_error(const struct dgr_arm *arm, const double *q, const double *TR, const double *Tt)
{
    double R[9], t[3], ws[18], ps[18], e = 0.0, et = 0.0;
    dgr_frames(arm, q, R, t, ws, ps);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double v = R[3 * i] * arm->M[j] + R[3 * i + 1] * arm->M[4 + j] + R[3 * i + 2] * arm->M[8 + j];
            double d = fabs(v - TR[3 * i + j]);
            e = d > e ? d : e;
        }
        double v = R[3 * i] * arm->M[3] + R[3 * i + 1] * arm->M[7] + R[3 * i + 2] * arm->M[11] + t[i];
        double d = fabs(v - Tt[i]);
        et = d > et ? d : et;
    }
    et /= arm->scale;
    e = et > e ? et : e;
    return e < HUGE_VAL ? e : HUGE_VAL;
}

/* The space Jacobian (6 x 6 row major: rows axes, then moment rows) of the
 * frames, the moment rows ws x (c - ps) (c = 0: -ws x ps).  ops: not counted */
static void dgr_jacobian(const double *ws, const double *ps, const double *c, double *J)
{
    for (int j = 0; j < 6; j++) {
        const double *w = ws + 3 * j;
        double r[3] = {c[0] - ps[3 * j], c[1] - ps[3 * j + 1], c[2] - ps[3 * j + 2]};
        J[0 * 6 + j] = w[0];
        J[1 * 6 + j] = w[1];
        J[2 * 6 + j] = w[2];
        J[3 * 6 + j] = w[1] * r[2] - w[2] * r[1];
        J[4 * 6 + j] = w[2] * r[0] - w[0] * r[2];
        J[5 * 6 + j] = w[0] * r[1] - w[1] * r[0];
    }
}

/* general_runtime.det_measures for one q.  ops: not counted */
static double dgr_det_measure(const struct dgr_arm *arm, const double *q)
{
    double R[9], t[3], ws[18], ps[18], J[36], zero[3] = {0.0, 0.0, 0.0};
    int piv[6];
    dgr_frames(arm, q, R, t, ws, ps);
    dgr_jacobian(ws, ps, zero, J);
    int sign = dgr_lu(6, J, piv, 0.0);
    double d = (double)sign;
    for (int i = 0; i < 6 && sign != 0; i++) {
        d *= J[7 * i];
    }
    return fabs(d) / (arm->scale * arm->scale * arm->scale);
}

/* general_runtime.polish_batch for one q (in place, wrapped to [-pi, pi)):
 * up to DGR_NEWTON_STEPS steps dq = pinv(J) e, stopping once max |dq| <= 1e-13
 * or dq is not finite; a step that does not decrease |e|^2 (position part in
 * units of the scale) is undone and ends the polish (a singular configuration:
 * the step along J's near-null direction is round-off over a tiny singular
 * value).  ops: not counted */
static void dgr_polish(const struct dgr_arm *arm, double *q, const double *TR, const double *Tt)
{
    double Rt[9], tt[3];
    const double *M = arm->M;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            Rt[3 * i + j] = TR[3 * i] * M[4 * j] + TR[3 * i + 1] * M[4 * j + 1] + TR[3 * i + 2] * M[4 * j + 2];
        }
    }
    for (int i = 0; i < 3; i++) {
        tt[i] = Tt[i] - (Rt[3 * i] * M[3] + Rt[3 * i + 1] * M[7] + Rt[3 * i + 2] * M[11]);
    }
    double prev_q[6], prev_e = HUGE_VAL;
    for (int i = 0; i < 6; i++) {
        prev_q[i] = q[i];
    }
    for (int step = 0; step <= DGR_NEWTON_STEPS; step++) {
        double R[9], t[3], ws[18], ps[18], J[36], V[36], s[6], E[9], e[6], dq[6], e2 = 0.0;
        dgr_frames(arm, q, R, t, ws, ps);
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                E[3 * i + j] = Rt[3 * i] * R[3 * j] + Rt[3 * i + 1] * R[3 * j + 1] + Rt[3 * i + 2] * R[3 * j + 2];
            }
        }
        e[0] = 0.5 * (E[7] - E[5]);
        e[1] = 0.5 * (E[2] - E[6]);
        e[2] = 0.5 * (E[3] - E[1]);
        for (int i = 0; i < 3; i++) {
            e[3 + i] = tt[i] - t[i];
        }
        for (int i = 0; i < 6; i++) {
            double v = i < 3 ? e[i] : e[i] / arm->scale;
            e2 += v * v;
        }
        if (!(e2 < prev_e)) {  /* the last step did not help (or e is not finite): undo it */
            for (int i = 0; i < 6; i++) {
                q[i] = prev_q[i];
            }
            break;
        }
        if (step == DGR_NEWTON_STEPS) {
            break;
        }
        dgr_jacobian(ws, ps, t, J);
        double LU[36], lo = HUGE_VAL, hi = 0.0, big = 0.0;
        int piv[6], finite = 1;
        for (int i = 0; i < 36; i++) {
            LU[i] = J[i];
        }
        if (dgr_lu(6, LU, piv, 0.0) != 0) {
            for (int i = 0; i < 6; i++) {
                lo = fabs(LU[7 * i]) < lo ? fabs(LU[7 * i]) : lo;
                hi = fabs(LU[7 * i]) > hi ? fabs(LU[7 * i]) : hi;
            }
        }
        if (lo > 1e-10 * hi) {  /* well conditioned: pinv(J) e = J^-1 e */
            for (int i = 0; i < 6; i++) {
                dq[i] = e[i];
            }
            dgr_lu_solve(6, LU, piv, dq);
        } else {  /* pinv(J) e = V S^-2 (U S)^T e (dgr_svd leaves U S in J), s_j > 1e-15 max s */
            double c[6], smax = 0.0;
            if (dgr_svd(6, 6, J, s, V) != 0) {
                return;
            }
            for (int j = 0; j < 6; j++) {
                smax = s[j] > smax ? s[j] : smax;
            }
            for (int j = 0; j < 6; j++) {
                double v = 0.0;
                for (int i = 0; i < 6; i++) {
                    v += J[6 * i + j] * e[i];
                }
                c[j] = s[j] > 1e-15 * smax ? v / (s[j] * s[j]) : 0.0;
            }
            for (int i = 0; i < 6; i++) {
                double v = 0.0;
                for (int j = 0; j < 6; j++) {
                    v += V[6 * i + j] * c[j];
                }
                dq[i] = v;
            }
        }
        for (int i = 0; i < 6; i++) {
            finite = finite && fabs(dq[i]) < HUGE_VAL;
            big = fabs(dq[i]) > big ? fabs(dq[i]) : big;
        }
        if (!finite) {
            break;
        }
        prev_e = e2;
        for (int i = 0; i < 6; i++) {
            prev_q[i] = q[i];
            q[i] += dq[i];
        }
        if (!(big > 1e-13)) {
            break;
        }
    }
    for (int i = 0; i < 6; i++) {
        q[i] = dgr_wrap(q[i]);
    }
}

/* The lifted matrix (rows x cols) of the 6 x 9 equations S (general_runtime
 * _lift / _macaulay) into out.  ops: not counted */
static void dgr_lift(int macaulay, const double *S, double *out)
{
    int rows = macaulay ? 24 : 12, cols = macaulay ? 16 : 12;
    for (int i = 0; i < rows * cols; i++) {
        out[i] = 0.0;
    }
    for (int a = 0; a < 3; a++) {
        for (int b = 0; b < 3; b++) {
            for (int r = 0; r < 6; r++) {
                double v = S[9 * r + 3 * a + b];
                if (macaulay) {
                    out[(r) * 16 + 4 * a + b] = v;
                    out[(6 + r) * 16 + 4 * (a + 1) + b] = v;
                    out[(12 + r) * 16 + 4 * a + b + 1] = v;
                    out[(18 + r) * 16 + 4 * (a + 1) + b + 1] = v;
                } else {
                    out[r * 12 + 3 * a + b] = v;
                    out[(6 + r) * 12 + 3 * (a + 1) + b] = v;
                }
            }
        }
    }
}

/* out (size x size) = W X (X: 24 x 16) for the macaulay lift, X itself for "x".
 * ops: not counted */
static void dgr_project(const struct dgr_arm *arm, const double *X, double *out)
{
    if (!arm->macaulay) {
        for (int i = 0; i < 144; i++) {
            out[i] = X[i];
        }
        return;
    }
    for (int i = 0; i < 16; i++) {  /* row i of out: sum over k of W[i][k] X[k] (row by row: contiguous) */
        double *o = out + 16 * i;
        for (int j = 0; j < 16; j++) {
            o[j] = 0.0;
        }
        for (int k = 0; k < 24; k++) {
            double w = arm->W[24 * i + k];
            const double *x = X + 16 * k;
            for (int j = 0; j < 16; j++) {
                o[j] += w * x[j];
            }
        }
    }
}

/* x of the 2-angle monomials z (shape (4, 3) "x" or (4, 4) "macaulay", ratio
 * along axis 0 (along_rows) or 1): 2 atan2(sum z[+1] z, sum z^2).  ops: not counted */
static double dgr_ratio_angle(const double *z, int nr, int nc, int along_rows)
{
    double num = 0.0, den = 0.0;
    for (int i = 0; i < nr; i++) {
        for (int j = 0; j < nc; j++) {
            if (along_rows ? i + 1 < nr : j + 1 < nc) {
                double v = z[nc * i + j], w = along_rows ? z[nc * (i + 1) + j] : z[nc * i + j + 1];
                num += w * v;
                den += v * v;
            }
        }
    }
    return 2.0 * atan2(num, den);
}

#ifdef DGR_FALLBACK
/* The smallest singular value of the 6 x 6 Jacobian at q, its translation rows (the
 * tool origin's velocity) in units of the arm's length scale: the singular measure of
 * a near-ideal arm's polish (near.py SINGULAR_TOL), for its fallback's flags;
 * general_runtime.sigma_min for one joint vector.
 * ops: not counted */
static double dgr_sigma_min(const struct dgr_arm *arm, const double *q)
{
    double R[9], t[3], ws[18], ps[18], J[36], s[6], c[3];
    dgr_frames(arm, q, R, t, ws, ps);
    for (int i = 0; i < 3; i++) {
        c[i] = R[3 * i] * arm->M[3] + R[3 * i + 1] * arm->M[7] + R[3 * i + 2] * arm->M[11] + t[i];
    }
    dgr_jacobian(ws, ps, c, J);
    for (int i = 18; i < 36; i++) {
        J[i] /= arm->scale;
    }
    if (dgr_svd(6, 6, J, s, 0) != 0) {
        return 0.0;
    }
    double lo = s[0];
    for (int i = 1; i < 6; i++) {
        lo = s[i] < lo ? s[i] : lo;
    }
    return lo;
}
#endif

/* The general 6R IK of one pose: qv (14 x 9, the fill program's right side), TR
 * (the target rotation, row major), Tt (its position) -> up to slots solutions
 * q[][6] and flags (bit 0 exact, bit 1 least-squares, bit 2 singular, set with
 * bit 0: FK reproduces the pose, |det J| / L^3 <= singular_tol); returns their
 * count.  general_runtime.candidates_batch and solve_batch for one pose.
 * ops: not counted (loops, eigen solver) */
static int dgr_solve(const struct dgr_arm *arm, const double *qv, const double *TR, const double *Tt,
                     int slots, double q[][6], int flags[])
{
    static const int pairs[9][2] = {{2, 2}, {2, 1}, {1, 2}, {1, 1}, {2, 0}, {1, 0}, {0, 2}, {0, 1}, {0, 0}};
    const int size = arm->macaulay ? 16 : 12, rows = arm->macaulay ? 24 : 12, nz1 = 4, nz2 = arm->macaulay ? 4 : 3;
    const int n2 = 2 * size;
    double P[378], A[378], Q8[112], beta[8], N[6 * 14], H[81];
    double AB[3][54];  /* N A_j H: Ab, Bb, Cb */
    /* P, Q8 and the arrangement */
    for (int i = 0; i < 378; i++) {
        P[i] = arm->P0[i];
    }
    for (int r = 0; r < 14; r++) {
        P[27 * r + 24] -= qv[9 * r + 8];
        for (int k = 0; k < 8; k++) {
            Q8[8 * r + k] = qv[9 * r + k];
        }
    }
    /* H: X45 (1 + x4^2)(1 + x5^2) = H x (general_runtime._half_angle_matrix) */
    {
        static const double f[3][3] = {{1.0, 0.0, 1.0}, {1.0, 0.0, -1.0}, {0.0, 2.0, 0.0}}; /* 1, c, s */
        for (int m = 0; m < 9; m++) {
            for (int a = 0; a < 3; a++) {
                for (int b = 0; b < 3; b++) {
                    H[9 * m + 3 * a + b] = f[pairs[m][0]][a] * f[pairs[m][1]][b];
                }
            }
        }
    }
    /* N: the left null space of Q8 (the last 6 columns of Q of its QR) */
    dgr_qr(14, 8, Q8, beta);
    for (int c = 0; c < 6; c++) {
        double x[14];
        for (int i = 0; i < 14; i++) {
            x[i] = (i == 8 + c) ? 1.0 : 0.0;
        }
        for (int k = 7; k >= 0; k--) {
            dgr_reflect(14, 8, Q8, beta, k, x);
        }
        for (int i = 0; i < 14; i++) {
            N[14 * c + i] = x[i];
        }
    }
    /* the candidates of the real eigenvalues: of the variable, and where two of its real
     * eigenvalues coincide (within DGR_CLUSTER_TOL (1 + |x|)) of the alternates too */
    double cq[3 * DGR_MAX_N][6], err[3 * DGR_MAX_N], okx[DGR_MAX_N];
    int nc = 0, nok = 0, clustered = 0, main = 0;
    for (int pass = 0; pass <= arm->n_alt; pass++) {
        const int *perm = pass ? arm->alt_perm[pass - 1] : arm->perm;
        const int var = pass ? arm->alt_var[pass - 1] : arm->var;
        if (pass == 1) {
            for (int i = 0; i < nok && !clustered; i++) {
                for (int j = 0; j < i && !clustered; j++) {
                    clustered = fabs(okx[i] - okx[j]) <= DGR_CLUSTER_TOL * (1.0 + fabs(okx[i]));
                }
            }
        }
        if (pass >= 1 && !clustered) {
            break;
        }
        if (pass == 1) {
            main = nc;  /* the variable's candidates; the alternates' follow */
        }
        for (int i = 0; i < 378; i++) {
            A[i] = P[perm[i]];
        }
        /* Ab, Bb, Cb = N A_j H (6 x 9) */
        for (int j = 0; j < 3; j++) {
            double NA[54];
            for (int r = 0; r < 6; r++) {
                for (int m = 0; m < 9; m++) {
                    double v = 0.0;
                    for (int i = 0; i < 14; i++) {
                        v += N[14 * r + i] * A[27 * i + 3 * m + j];
                    }
                    NA[9 * r + m] = v;
                }
            }
            for (int r = 0; r < 6; r++) {
                for (int m = 0; m < 9; m++) {
                    double v = 0.0;
                    for (int k = 0; k < 9; k++) {
                        v += NA[9 * r + k] * H[9 * k + m];
                    }
                    AB[j][9 * r + m] = v;
                }
            }
        }
        /* the four pencils (delta 0, pi/2; reversed or not): the one with the best-conditioned
         * lead; the lifts and the projection are linear: W lift(Ab), W lift(Bb), W lift(Cb) once */
        double big[3][DGR_MAX_ROWS * DGR_MAX_COLS], pr[3][DGR_MAX_COLS * DGR_MAX_COLS];
        double lead[DGR_MAX_COLS * DGR_MAX_COLS], tail[DGR_MAX_COLS * DGR_MAX_COLS], mid[DGR_MAX_COLS * DGR_MAX_COLS];
        double best = HUGE_VAL, cs[2][2];
        int pick = 0;
        for (int j = 0; j < 3; j++) {
            dgr_lift(arm->macaulay, AB[j], big[j]);
            dgr_project(arm, big[j], pr[j]);
        }
        for (int d = 0; d < 2; d++) {
            cs[d][0] = cos(d ? 0.5 * DGR_PI : 0.0);
            cs[d][1] = sin(d ? 0.5 * DGR_PI : 0.0);
        }
        for (int o = 0; o < 4; o++) {
            double cd = cs[o / 2][0], sd = cs[o / 2][1], sg = (o % 2) ? 1.0 : -1.0;
            for (int i = 0; i < size * size; i++) {
                lead[i] = pr[0][i] + sg * (pr[1][i] * cd + pr[2][i] * sd);
            }
            double c = dgr_cond(size, size, lead);
            if (c < best) {
                best = c;
                pick = o;
            }
        }
        if (!(best < 1e15)) {
            continue;
        }
        int rev = pick % 2;
        double delta = pick < 2 ? 0.0 : 0.5 * DGR_PI, cd = cs[pick / 2][0], sd = cs[pick / 2][1];
        {  /* lead, mid, tail: lift(Ab -+ Bd), lift(2 Cd), lift(Ab +- Bd), projected and not */
            double sg = rev ? 1.0 : -1.0;
            double Mb[3][DGR_MAX_ROWS * DGR_MAX_COLS];
            for (int i = 0; i < rows * size; i++) {
                double Bd = big[1][i] * cd + big[2][i] * sd, Cd = big[2][i] * cd - big[1][i] * sd;
                Mb[0][i] = big[0][i] + sg * Bd;
                Mb[1][i] = 2.0 * Cd;
                Mb[2][i] = big[0][i] - sg * Bd;
            }
            for (int i = 0; i < size * size; i++) {
                double Bd = pr[1][i] * cd + pr[2][i] * sd, Cd = pr[2][i] * cd - pr[1][i] * sd;
                lead[i] = pr[0][i] + sg * Bd;
                mid[i] = 2.0 * Cd;
                tail[i] = pr[0][i] - sg * Bd;
            }
            for (int j = 0; j < 3; j++) {
                for (int i = 0; i < rows * size; i++) {
                    big[j][i] = Mb[j][i];
                }
            }
        }
        /* companion [[0, I], [-lead^-1 tail, -lead^-1 mid]] */
        double comp[DGR_MAX_N * DGR_MAX_N], Li[2][DGR_MAX_COLS * DGR_MAX_COLS], wr[DGR_MAX_N], wi[DGR_MAX_N];
        int piv[DGR_MAX_N];
        if (dgr_lu(size, lead, piv, 0.0) == 0) {
            continue;
        }
        for (int w = 0; w < 2; w++) {
            const double *src = w == 0 ? tail : mid;
            for (int j = 0; j < size; j++) {
                double x[DGR_MAX_COLS];
                for (int i = 0; i < size; i++) {
                    x[i] = src[size * i + j];
                }
                dgr_lu_solve(size, lead, piv, x);
                for (int i = 0; i < size; i++) {
                    Li[w][size * i + j] = x[i];
                }
            }
        }
        for (int i = 0; i < size; i++) {
            for (int j = 0; j < size; j++) {
                comp[n2 * i + j] = 0.0;
                comp[n2 * i + size + j] = (i == j) ? 1.0 : 0.0;
                comp[n2 * (size + i) + j] = -Li[0][size * i + j];
                comp[n2 * (size + i) + size + j] = -Li[1][size * i + j];
            }
        }
        if (dgr_eig(n2, comp, wr, wi) != 0) {
            continue;
        }
        for (int e = 0; e < n2; e++) {
            double x = wr[e];
            if (!(fabs(wi[e]) <= DGR_REAL_TOL * (1.0 + hypot(wr[e], wi[e])))) {
                continue;
            }
            /* z: the null vector of x^2 I + x Li_mid + Li_tail, by inverse iteration */
            double Qm[DGR_MAX_COLS * DGR_MAX_COLS], z[DGR_MAX_COLS], norm = 0.0;
            for (int i = 0; i < size * size; i++) {
                norm += fabs(Qm[i] = x * Li[1][i] + Li[0][i]);
            }
            for (int i = 0; i < size; i++) {
                Qm[size * i + i] += x * x;
                norm += x * x;
            }
            dgr_lu(size, Qm, piv, 1e-300 + 1e-17 * norm);
            for (int i = 0; i < size; i++) {
                z[i] = 1.0;
            }
            for (int it = 0; it < 2; it++) {
                dgr_lu_solve(size, Qm, piv, z);
                double mx = 0.0;
                for (int i = 0; i < size; i++) {
                    mx = fabs(z[i]) > mx ? fabs(z[i]) : mx;
                }
                if (!(mx > 0.0 && mx < HUGE_VAL)) {
                    break;
                }
                for (int i = 0; i < size; i++) {
                    z[i] /= mx;
                }
            }
            if (arm->macaulay) {  /* eigenvalues of the projection only: the lift keeps full column rank there */
                /* the lift M(x) (24 x 16) loses rank: |M(x) z| <= RANK_TOL |M(x)|_F |z| (|M z| / |z| bounds
                 * its smallest singular value from above, |M|_F its largest, within sqrt(16)) */
                double r2 = 0.0, m2 = 0.0, z2 = 0.0;
                for (int i = 0; i < rows; i++) {
                    double v = 0.0;
                    for (int j = 0; j < size; j++) {
                        double mij = big[0][size * i + j] * x * x + big[1][size * i + j] * x + big[2][size * i + j];
                        v += mij * z[j];
                        m2 += mij * mij;
                    }
                    r2 += v * v;
                }
                for (int j = 0; j < size; j++) {
                    z2 += z[j] * z[j];
                }
                if (!(r2 <= DGR_RANK_TOL * DGR_RANK_TOL * m2 * z2)) {
                    /* a multiple eigenvalue (another real one within DGR_CLUSTER_TOL (1 + |x|)):
                     * inverse iteration's z need not be in M(x)'s null space; the rank test by
                     * M(x)'s extreme singular values, as general_runtime.py's */
                    int multiple = 0;
                    for (int f = 0; f < n2 && !multiple; f++) {
                        multiple = f != e && fabs(wi[f]) <= DGR_REAL_TOL * (1.0 + hypot(wr[f], wi[f]))
                                   && fabs(wr[f] - x) <= DGR_CLUSTER_TOL * (1.0 + fabs(x));
                    }
                    if (!multiple) {
                        continue;
                    }
                    double Mx[DGR_MAX_ROWS * DGR_MAX_COLS], sv[DGR_MAX_COLS], smin = HUGE_VAL, smax = 0.0;
                    for (int i = 0; i < rows * size; i++) {
                        Mx[i] = big[0][i] * x * x + big[1][i] * x + big[2][i];
                    }
                    if (dgr_svd(rows, size, Mx, sv, 0) != 0) {
                        continue;
                    }
                    for (int j = 0; j < size; j++) {
                        smin = sv[j] < smin ? sv[j] : smin;
                        smax = sv[j] > smax ? sv[j] : smax;
                    }
                    if (!(smin <= DGR_RANK_TOL * smax)) {
                        continue;
                    }
                }
            }
            if (pass == 0) {
                okx[nok++] = x;
            }
            double th = (rev ? 2.0 * atan2(1.0, x) : 2.0 * atan2(x, 1.0)) + delta;
            double tha = dgr_ratio_angle(z, nz1, nz2, 1), thb = dgr_ratio_angle(z, nz1, nz2, 0);
            double t3 = var == 3 ? th : tha, t4 = var == 3 ? tha : var == 4 ? th : thb;
            double t5 = var == 5 ? th : thb;
            /* theta1, theta2: least squares Q8 X12 = P(theta3) X45 */
            double s4 = sin(t4), c4 = cos(t4), s5 = sin(t5), c5 = cos(t5), c3 = cos(t3), s3 = sin(t3);
            double X45[9] = {s4 * s5, s4 * c5, c4 * s5, c4 * c5, s4, c4, s5, c5, 1.0}, b[14];
            for (int r = 0; r < 14; r++) {
                double v = 0.0;
                for (int m = 0; m < 9; m++) {
                    const double *p = P + 27 * r + 3 * m;
                    v += (p[0] + p[1] * c3 + p[2] * s3) * X45[m];
                }
                b[r] = v;
            }
            for (int k = 0; k < 8; k++) {
                dgr_reflect(14, 8, Q8, beta, k, b);
            }
            for (int i = 7; i >= 0; i--) {
                double v = b[i];
                for (int j = i + 1; j < 8; j++) {
                    v -= Q8[8 * i + j] * b[j];
                }
                b[i] = v / Q8[8 * i + i];
            }
            double qq[6] = {atan2(b[4], b[5]), atan2(b[6], b[7]), t3, t4, t5, 0.0};
            /* theta6: R(k6, theta6) = (R1 ... R5)^T R(g) */
            {
                double R5[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}, Ri[9], Rn[9], Rg[9], v[3], u[3];
                const double *k6 = arm->K + 15, *M = arm->M;
                for (int j = 0; j < 5; j++) {
                    dgr_rot(arm->K + 3 * j, qq[j], Ri);
                    dgr_mul3(R5, Ri, Rn);
                    for (int i = 0; i < 9; i++) {
                        R5[i] = Rn[i];
                    }
                }
                for (int i = 0; i < 3; i++) {
                    for (int j = 0; j < 3; j++) {
                        Rg[3 * i + j] = TR[3 * i] * M[4 * j] + TR[3 * i + 1] * M[4 * j + 1] + TR[3 * i + 2] * M[4 * j + 2];
                    }
                }
                v[0] = 0.0;
                v[1] = k6[2];
                v[2] = -k6[1];
                if (sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) < 0.5) {
                    v[0] = -k6[2];
                    v[1] = 0.0;
                    v[2] = k6[0];
                }
                double vn = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                for (int i = 0; i < 3; i++) {
                    v[i] /= vn;
                }
                for (int i = 0; i < 3; i++) {  /* u = R6 v, R6 = R5^T Rg */
                    double w = 0.0;
                    for (int k = 0; k < 3; k++) {
                        double r6 = R5[i] * Rg[k] + R5[3 + i] * Rg[3 + k] + R5[6 + i] * Rg[6 + k];
                        w += r6 * v[k];
                    }
                    u[i] = w;
                }
                double cx[3] = {v[1] * u[2] - v[2] * u[1], v[2] * u[0] - v[0] * u[2], v[0] * u[1] - v[1] * u[0]};
                qq[5] = atan2(cx[0] * k6[0] + cx[1] * k6[1] + cx[2] * k6[2], u[0] * v[0] + u[1] * v[1] + u[2] * v[2]);
            }
            int finite = 1;
            for (int j = 0; j < 6; j++) {
                finite = finite && fabs(qq[j]) < HUGE_VAL;
            }
            if (!finite) {
                continue;
            }
            dgr_polish(arm, qq, TR, Tt);
            for (int j = 0; j < 6; j++) {
                cq[nc][j] = qq[j];
            }
            err[nc] = dgr_pose_error(arm, qq, TR, Tt);
            nc++;
        }
    }
    /* kept: reproduce the pose, or, if none does, every finite one; a double root
     * polished twice: the copy with the smaller error stays */
    int reached = 0, kept[3 * DGR_MAX_N], order[3 * DGR_MAX_N];
    for (int i = 0; i < nc; i++) {
        reached = reached || err[i] <= arm->pose_tol;
    }
    for (int i = 0; i < nc; i++) {
        kept[i] = reached ? err[i] <= arm->pose_tol : err[i] < HUGE_VAL;
        int j = i;
        while (j > 0 && err[order[j - 1]] > err[i]) {
            order[j] = order[j - 1];
            j--;
        }
        order[j] = i;
    }
    for (int a = 0; a < nc; a++) {
        int i = order[a];
        if (!kept[i]) {
            continue;
        }
        for (int b = 0; b < a; b++) {
            int j = order[b];
            double d = 0.0;
            if (!kept[j]) {
                continue;
            }
            for (int k = 0; k < 6; k++) {
                double v = fabs(dgr_wrap(cq[j][k] - cq[i][k]));
                d = v > d ? v : d;
            }
            /* the same solution from the variable and from an alternate: within DGR_ALTERNATE_TOL */
            if (d <= (clustered && (i >= main) != (j >= main) ? DGR_ALTERNATE_TOL : DGR_MERGE_TOL)) {
                kept[i] = 0;
                break;
            }
        }
    }

    /* out: in candidate order, duplicates (duplicate_tol) dropped, up to slots */
    int m = 0;
    for (int i = 0; i < nc && m < slots; i++) {
        if (!kept[i]) {
            continue;
        }
        int dup = 0;
        for (int j = 0; j < m && !dup; j++) {
            double d = 0.0;
            for (int k = 0; k < 6; k++) {
                double v = fabs(dgr_wrap(q[j][k] - cq[i][k]));
                d = v > d ? v : d;
            }
            dup = d <= arm->duplicate_tol;
        }
        if (dup) {
            continue;
        }
        for (int k = 0; k < 6; k++) {
            q[m][k] = cq[i][k];
        }
        flags[m] = err[i] > arm->pose_tol ? 2 : dgr_det_measure(arm, cq[i]) > arm->singular_tol ? 1 : 5;
        m++;
    }
    return m;
}

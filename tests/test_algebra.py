"""The symbolic algebra against independent numeric computations."""
import numpy as np
import pytest
import sympy as sp

from derive.algebra import dualquat as dq
from derive.algebra import quaternion as qa
from derive.algebra import se3

rng = np.random.default_rng(7)


def hamilton(a, b):
    """Quaternion product from the matrix form L(a) b, written independently."""
    w, x, y, z = a
    L = np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])
    return L @ b


def expm(A, terms=40):
    """Matrix exponential by scaling and squaring of a Taylor series."""
    k = max(0, int(np.ceil(np.log2(max(np.abs(A).max(), 1e-300)))) + 2)
    B = A / 2 ** k
    out, term = np.eye(len(A)), np.eye(len(A))
    for i in range(1, terms):
        term = term @ B / i
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def num(v):
    return np.array([float(x) for x in v])


def unit_quat():
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_quaternion_product_matches_matrix_form():
    for _ in range(20):
        a, b = rng.normal(size=4), rng.normal(size=4)
        assert np.allclose(num(qa.qmul(a, b)), hamilton(a, b), atol=1e-14)


def test_ij_equals_k():
    i, j = (0, 1, 0, 0), (0, 0, 1, 0)
    assert tuple(qa.qmul(i, j)) == (0, 0, 0, 1)


def test_rotation_of_point_matches_axis_angle_exponential():
    for _ in range(20):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        th = rng.uniform(-np.pi, np.pi)
        v = rng.normal(size=3)
        r = qa.axis_angle(d, np.cos(th / 2), np.sin(th / 2))
        K = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        assert np.allclose(num(qa.qrotate(r, v)), expm(K * th) @ v, atol=1e-12)
        M = np.array(qa.to_matrix(r), dtype=float)
        assert np.allclose(M, expm(K * th), atol=1e-12)


def test_twist_exponential_matches_matrix_exponential_of_twist():
    for revolute in (True, False):
        for _ in range(10):
            w = rng.normal(size=3)
            w /= np.linalg.norm(w)
            p = rng.normal(size=3)
            th = rng.uniform(-3, 3)
            T = se3.twist_exp(list(w), list(p), revolute, c=np.cos(th), s=np.sin(th), q=th)
            xi = np.zeros((4, 4))
            if revolute:
                xi[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
                xi[:3, 3] = -np.cross(w, p)  # v = -w x p (seed eq. 4.3)
            else:
                xi[:3, 3] = w
            assert np.allclose(np.array(T, dtype=float), expm(xi * th), atol=1e-12)


def test_dual_quaternion_composition_and_translation():
    for _ in range(20):
        ra, rb = unit_quat(), unit_quat()
        ta, tb = rng.normal(size=3), rng.normal(size=3)
        a, b = dq.dq_from_rt(ra, ta), dq.dq_from_rt(rb, tb)
        r, d = dq.dq_mul(a, b)
        # independent: compose homogeneous matrices
        def H(r, t):
            T = np.eye(4)
            T[:3, :3] = np.array(qa.to_matrix(r), dtype=float)
            T[:3, 3] = t
            return T
        Tab = H(ra, ta) @ H(rb, tb)
        assert np.allclose(num(dq.dq_translation((r, d))), Tab[:3, 3], atol=1e-12)
        assert np.allclose(np.array(qa.to_matrix(num(r)), dtype=float), Tab[:3, :3], atol=1e-12)


def test_screw_dual_quaternion_is_rotation_about_line():
    for _ in range(10):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        p = rng.normal(size=3)
        th = rng.uniform(-3, 3)
        m = np.cross(p, d)
        s = dq.dq_screw(d, m, np.cos(th / 2), np.sin(th / 2))
        K = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        R = expm(K * th)
        assert np.allclose(num(dq.dq_translation(s)), (np.eye(3) - R) @ p, atol=1e-12)


def test_pluecker_line_transform_moves_the_line():
    for _ in range(10):
        r, t = unit_quat(), rng.normal(size=3)
        sigma = dq.dq_from_rt(r, t)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        p = rng.normal(size=3)
        (lr, ld) = dq.dq_mul(dq.dq_mul(sigma, dq.line(d, p)), dq.dq_conj(sigma))
        R = np.array(qa.to_matrix(r), dtype=float)
        d2, p2 = R @ d, R @ p + t
        assert np.allclose(num(lr), [0, *d2], atol=1e-12)
        assert np.allclose(num(ld), [0, *np.cross(p2, d2)], atol=1e-12)
        (lr2, ld2) = dq.transform_line(sigma, dq.line(d, p))
        assert np.allclose(num(ld2), num(ld), atol=1e-12)


@pytest.mark.parametrize("conv", ["standard", "modified"])
def test_dh_matrix_matches_elementary_product(conv):
    th, d, a, al = 0.3, 0.2, -0.4, 1.1
    def Rz(t):
        return np.array([[np.cos(t), -np.sin(t), 0, 0], [np.sin(t), np.cos(t), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    def Rx(t):
        return np.array([[1, 0, 0, 0], [0, np.cos(t), -np.sin(t), 0], [0, np.sin(t), np.cos(t), 0], [0, 0, 0, 1]])
    def Tr(x, y, z):
        T = np.eye(4)
        T[:3, 3] = x, y, z
        return T
    A = np.array(se3.dh_matrix(conv, sp.Float(th), d, a, sp.Float(al)), dtype=float)
    ref = (Rz(th) @ Tr(0, 0, d) @ Tr(a, 0, 0) @ Rx(al)) if conv == "standard" else \
        (Rx(al) @ Tr(a, 0, 0) @ Rz(th) @ Tr(0, 0, d))
    assert np.allclose(A, ref, atol=1e-14)

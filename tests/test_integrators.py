"""Newmark-β and Zhai's explicit method against the single-DOF exact solution."""
import numpy as np
import pytest
import scipy.sparse as sp

from fmus.fem.integrators import NewmarkBeta, ZhaiExplicit

MASS, STIFFNESS = 2.0, 800.0
OMEGA = np.sqrt(STIFFNESS / MASS)


def sdof(damping=0.0):
    return (sp.csr_matrix([[MASS]]), sp.csr_matrix([[damping]]), sp.csr_matrix([[STIFFNESS]]))


@pytest.mark.parametrize("method", ["newmark", "zhai"])
def test_damped_free_vibration_matches_exact(method):
    zeta = 0.05
    c = 2 * zeta * np.sqrt(STIFFNESS * MASS)
    dt = 2 * np.pi / OMEGA / 400
    integ = NewmarkBeta(*sdof(c), dt) if method == "newmark" else ZhaiExplicit(*sdof(c), dt)
    integ.initialize([0.01], [0.0])
    times, values = [0.0], [0.01]
    for _ in range(800):
        integ.step([0.0])
        times.append(integ.time)
        values.append(integ.u[0])
    t = np.array(times)
    wd = OMEGA * np.sqrt(1 - zeta**2)
    exact = 0.01 * np.exp(-zeta * OMEGA * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    assert np.max(np.abs(np.array(values) - exact)) < 1e-3 * 0.01   # 0.1 % of the amplitude


def test_newmark_conserves_energy_without_damping():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(6, 6))
    K = sp.csr_matrix(A @ A.T + 6 * np.eye(6))
    M = sp.csr_matrix(np.diag(rng.uniform(1, 3, 6)))
    integ = NewmarkBeta(M, sp.csr_matrix((6, 6)), K, 0.05)   # coarse step: still conserving
    integ.initialize(rng.normal(size=6), rng.normal(size=6))
    e0 = integ.energy()
    for _ in range(2000):
        integ.step(np.zeros(6))
    assert integ.energy() == pytest.approx(e0, rel=1e-9)


def zhai_amplitude_growth(omega_dt):
    dt = omega_dt / OMEGA
    integ = ZhaiExplicit(*sdof(), dt, psi=0.5, phi=0.5)
    integ.initialize([1.0], [0.0])
    for _ in range(400):
        integ.step([0.0])
    return np.sqrt(integ.u[0] ** 2 + (integ.v[0] / OMEGA) ** 2)


def test_zhai_stability_limit_is_omega_dt_two():
    # spectral radius 1 up to ωΔt = 2 (neutral, no growth), 1.5625 at ωΔt = 2.05
    assert zhai_amplitude_growth(1.0) < 1.5
    assert zhai_amplitude_growth(1.98) < 5.0
    assert zhai_amplitude_growth(2.05) > 1e20


@pytest.mark.parametrize("cls", [NewmarkBeta, ZhaiExplicit])
def test_snapshot_restore_is_bit_identical(cls):
    integ = cls(*sdof(3.0), 1e-3)
    integ.initialize([0.01], [0.2])
    for _ in range(5):
        integ.step([1.0])
    snap = integ.snapshot()
    integ.step([2.0])
    first = integ.u.copy(), integ.v.copy(), integ.a.copy()
    integ.restore(snap)
    integ.step([2.0])
    for a, b in zip(first, (integ.u, integ.v, integ.a)):
        assert np.array_equal(a, b)


def test_bad_time_step_is_rejected():
    with pytest.raises(ValueError, match=r"time_step .* allowed range \(0, inf\)"):
        NewmarkBeta(*sdof(), 0.0)


def _shuffled_chain(n, rng, order, bandwidth=4, scale=1.0, diagonal=4.0):
    """A symmetric banded matrix in a shuffled DOF order (so the kernel's RCM ordering and
    profile are not trivial), with explicit zeros stored in its pattern."""
    rows, cols, vals = [], [], []
    for offset in range(1, bandwidth + 1):
        i = np.arange(n - offset)
        v = scale * rng.uniform(-1.0, 1.0, i.size)
        v[::5] = 0.0                                       # stored zeros
        rows += [i, i + offset]
        cols += [i + offset, i]
        vals += [v, v]
    A = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n)).tocsr()
    A = A + sp.diags(scale * (diagonal * bandwidth + rng.uniform(0.0, 1.0, n)))
    return sp.csr_matrix(A[order][:, order])


@pytest.mark.parametrize("symmetric_damping", [True, False])
def test_compiled_newmark_step_equals_a_sparse_direct_reference(symmetric_damping):
    """The kernel's Newmark step (profile Cholesky after RCM, M and C without stored zeros
    in symmetric storage) against Newmark written out with scipy's sparse LU: the same
    states to round-off.  An unsymmetric C has no Cholesky factor of K_eff: the integrator
    takes the sparse LU instead of the kernel, with the same states."""
    from fmus.fem.kernel import library
    if library() is None:
        pytest.skip("the compiled kernel is not built")
    rng = np.random.default_rng(4)
    n, h = 240, 1e-3
    order = rng.permutation(n)                      # one DOF order for the three matrices
    M = _shuffled_chain(n, rng, order, scale=1.0)
    K = _shuffled_chain(n, rng, order, scale=1e6)
    C = _shuffled_chain(n, rng, order, scale=10.0)
    if not symmetric_damping:      # a_ij != a_ji in C alone (K_eff is factorised from its upper half)
        skew = sp.diags(rng.uniform(0.0, 1e-3, n - 1), 1)
        C = sp.csr_matrix(C + skew - skew.T)
    kernel = NewmarkBeta(M, C, K, h)
    assert (kernel.struct is not None) == symmetric_damping
    beta, gamma = 0.25, 0.5
    c_mass, c_damp = 1.0 / (beta * h * h), gamma / (beta * h)
    solve = sp.linalg.splu(sp.csc_matrix(K + c_mass * M + c_damp * C)).solve
    u, v, a = np.zeros(n), np.zeros(n), np.zeros(n)
    kernel.initialize(u.copy(), v.copy(), acceleration=a.copy())
    for _ in range(40):
        force = rng.normal(0.0, 1.0, n)
        a_off = -c_mass * u - v / (beta * h) - (0.5 / beta - 1.0) * a
        v_off = -c_damp * u + (1.0 - gamma / beta) * v + h * (1.0 - 0.5 * gamma / beta) * a
        u = solve(force - M @ a_off - C @ v_off)
        a, v = c_mass * u + a_off, c_damp * u + v_off
        kernel.step(force)
    for mine, reference in ((kernel.u, u), (kernel.v, v), (kernel.a, a)):
        assert np.max(np.abs(mine - reference)) <= 1e-10 * np.max(np.abs(reference))

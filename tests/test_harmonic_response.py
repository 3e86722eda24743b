"""The moving-frame response H(Omega) against independent physics: finite differences of steady
forces, a brute-force time-domain run of many coils, a closed form, limits and symmetries."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from maglev_drake.config import ConfigError
from maglev_drake.em import harmonic_response as hr
from maglev_drake.em.circuit import coil_parameters, coupling
from maglev_drake.em.coil_window import coupling_terms, window_coupling
from maglev_drake.em.force_tables import FRONT_MARGIN, current_kernel, steady_forces

V, MMF = 14.0, 310.0
I2 = (1e3 * MMF) ** 2
# SCM heights near the coupled trim at 14 m/s, 310 kAt (m, paper, down), front to rear
Z0 = np.array([0.0411, 0.0399, 0.0362, 0.0350])


def test_hessian_of_the_coupling_matches_complex_step(ref_cfg):
    """Second derivatives of the closed form against complex-step derivatives of circuit.coupling
    (exact to rounding; the coupling is analytic in dx and z): 1e-12 of the peak asserted."""
    par = coil_parameters(ref_cfg)
    dx = np.linspace(-2.3, 2.3, 1501)
    z = np.array([0.041, -0.02, 0.08])
    got = window_coupling(coupling_terms(par), par.turns, np.broadcast_to(dx, (3, dx.size)), z,
                          hessian=True)
    hc = 1e-30
    cz = coupling(par, dx[None], z[:, None] + 1j * hc)
    cx = coupling(par, dx[None] + 1j * hc, z[:, None])
    ref = (cz[1].real, cz[3].real, cx[1].imag / hc, cz[1].imag / hc, cz[3].imag / hc)
    for g, r in zip(got, ref):
        assert_allclose(g, r, rtol=0, atol=1e-12 * np.abs(r).max())


def test_coupling_grid_interpolation(ref_cfg):
    """Heights between the 1 mm nodes: Hermite/Lagrange interpolation against the closed form,
    relative to each quantity's peak: measured <= 2e-9 (M_x, M_z, M_xx), <= 4e-8 (M_xz,
    M_zz); 1e-7 asserted."""
    par = coil_parameters(ref_cfg)
    grid = hr.coupling_grid(par, ref_cfg.numerics.kernel_step, par.reach + FRONT_MARGIN)
    dx = ref_cfg.numerics.kernel_step * np.arange(-grid.n_half, grid.n_half + 1)
    for z in (0.03733, 0.0415, 0.0021, 0.0905):
        got, ref = grid.full(z), grid.exact(dx, z)
        for g, r in zip(got, ref):
            assert_allclose(g, r, rtol=0, atol=1e-7 * np.abs(r).max())


def _independent_mean_fz(cfg, v, z):
    """Coil-period mean F_z per SCM per A^2 with SCM k at z[k]: the force tables' method (one
    kernel per SCM height, coil currents superposed on discrete coils, forces summed over
    coils and averaged over 180 vehicle positions in one pitch)."""
    par = coil_parameters(cfg)
    X, pol, p = np.asarray(cfg.vehicle.scm_x), np.asarray(cfg.vehicle.polarity, float), par.pitch
    h, cut = cfg.numerics.kernel_step, par.reach + FRONT_MARGIN
    s = -cut + h * np.arange(int(round((cut + cfg.numerics.kernel_span) / h)) + 1)
    kern = current_kernel(par, v, np.asarray(z), s)
    x = np.arange(180) * p / 180
    j = np.arange(np.floor((X.min() - cut) / p) - 1, np.ceil((p + X.max() + cut) / p) + 2)
    srel = x[:, None] - j[None, :] * p
    i_coil = sum(pol[k] * np.interp(srel + X[k], s, kern[k], left=0, right=0) for k in range(4))
    out = []
    for l in range(4):
        dxl = srel + X[l]
        dMz = np.where(np.abs(dxl) <= cut, coupling(par, dxl, z[l])[3], 0.0)
        out.append(pol[l] * np.mean(np.sum(i_coil * dMz, axis=1)))
    return np.array(out)


@pytest.mark.slow
def test_steady_forces_and_H0_against_displaced_steady_state(ref_cfg):
    """Mean forces with each SCM at its own height, and H(0) against central differences
    (step 10 um) of them with ONE SCM displaced at a time, from the force tables' method.

    The two differ only in the coupling kept behind an SCM (the kernel's 5 m span there, the
    2.3 m cut here) and in the x-sampling: 3e-6 of max|H| measured, 1e-5 asserted; mean forces
    2e-6 measured, 1e-5 asserted.
    """
    side = hr.side_response(ref_cfg, V, Z0)
    f_ref = _independent_mean_fz(ref_cfg, V, Z0)
    assert_allclose(side.mean_forces()["fz"], f_ref, rtol=1e-5)
    H0 = side.response(0.0)
    assert np.all(H0.imag == 0)
    d = 1e-5
    fd = np.column_stack([-(_independent_mean_fz(ref_cfg, V, Z0 + d * e)
                            - _independent_mean_fz(ref_cfg, V, Z0 - d * e)) / (2 * d)
                          for e in np.eye(4)])
    assert_allclose(H0.real, fd, rtol=0, atol=1e-5 * np.abs(fd).max())
    # the wake: SCM 1 stiffens SCM 2 (and 3 SCM 4) by more than half their own stiffness
    assert H0[1, 0].real > 0.5 * H0[1, 1].real and H0[3, 2].real > 0.5 * H0[3, 3].real


def test_uniform_heights_reproduce_the_force_tables(ref_cfg):
    """All SCMs at one height: the mean forces are the force tables' Fourier means (same kernel,
    same window ahead, table coupling 5 m behind vs 2.3 m here): 1e-5 asserted."""
    z = 0.038
    ref = steady_forces(ref_cfg, V, [z])
    got = hr.side_response(ref_cfg, V, np.full(4, z)).mean_forces()
    assert_allclose(got["fz"], ref["fz"][0].mean(axis=-1), rtol=1e-5)
    assert_allclose(got["fx"], ref["fx"][0].mean(axis=-1), rtol=1e-5)
    assert_allclose(got["joule"], ref["joule"][0], rtol=1e-5)
    # steady power balance: propulsion power against drag = Joule loss
    assert_allclose(-V * got["fx"].sum(), got["joule"], rtol=1e-6)


def _brute_force_column(cfg, v, z0, k0, n_period, a=2e-4, margin=1.5, samples=48):
    """-dF_l/dz_k0 at Omega = 2 pi v / (n_period p) from the time domain: every coil of a line
    integrated (scipy DOP853, rtol 1e-7) with the SCMs moving over it at v, SCM k0 heaving
    z0 + a cos(Omega t) and, in a second copy, z0 - a cos(Omega t); the force difference /2 is
    Fourier-projected over one whole period (n_period coil periods), after the line's start
    has left the reach of every SCM. Couplings from coil_window.window_coupling (the coupled
    model's closed form), nothing from harmonic_response."""
    par = coil_parameters(cfg)
    terms = coupling_terms(par)
    X, pol, p = np.asarray(cfg.vehicle.scm_x), np.asarray(cfg.vehicle.polarity, float), par.pitch
    T = n_period * p / v
    om = 2 * np.pi / T
    x_start = -X.max() - margin                   # front SCM `margin` before the first coil
    t1 = (2 * margin + X.max() - X.min()) / v     # rear SCM `margin` past it
    n = int(np.ceil((x_start + v * (t1 + T) + X.max() + margin) / p)) + 1
    xj = p * np.arange(n)
    amp = np.array([a, -a])

    def grads(t, z):                              # t scalar or (ns,), z (2, 4[, ns])
        t = np.atleast_1d(t)
        dx = (x_start + v * t[None, :] + X[:, None])[..., None] - xj      # (4, ns, n)
        dx = np.broadcast_to(dx, (2,) + dx.shape).reshape(-1, n)
        zz = np.broadcast_to(z.reshape(2, 4, -1), (2, 4, t.size)).reshape(-1)
        gx, gz = window_coupling(terms, par.turns, dx, zz)
        return gx.reshape(2, 4, t.size, n), gz.reshape(2, 4, t.size, n)

    def rhs(t, y):
        z = np.tile(z0, (2, 1))
        zd = np.zeros((2, 4))
        z[:, k0] += amp * np.cos(om * t)
        zd[:, k0] = -amp * om * np.sin(om * t)
        gx, gz = grads(t, z)
        dpsi = np.einsum("k,rkj->rj", pol, gx[:, :, 0] * v + gz[:, :, 0] * zd[:, :, None])
        return (-(par.R * y.reshape(2, n) + dpsi) / par.L).ravel()

    sol = solve_ivp(rhs, (0.0, t1 + T), np.zeros(2 * n), method="DOP853", rtol=1e-7,
                    atol=1e-9, dense_output=True)
    assert sol.success
    ns = n_period * samples
    t = t1 + T * np.arange(ns) / ns
    i = sol.sol(t).reshape(2, n, ns)
    z = np.tile(z0[None, :, None], (2, 1, ns))
    z[:, k0] += amp[:, None] * np.cos(om * t)
    _, gz = grads(t, z)
    f = pol[None, :, None] * np.einsum("rjn,rknj->rkn", i, gz)            # (2, 4, ns) per A^2
    df = 0.5 * (f[0] - f[1])
    return om, -2 * np.mean(df * np.exp(-1j * om * t), axis=-1) / a


@pytest.mark.slow
def test_H_against_brute_force_time_domain(ref_cfg):
    """Column 1 (front SCM heaving: its wake reaches all three others) at 2.05 Hz, 14 m/s.

    Measured: 3.2e-6 of the column's largest entry (the diagonal), per entry 3e-6 (H_11),
    7e-7 (H_21), 1.4e-4 (H_31, 1/160 of H_11), 2e-3 (H_41, 1/700 of H_11). Asserted: 1e-4
    of the largest entry, and 1e-3 relative for every entry above 2e-3 of it. Third-order
    terms of the +-a difference are ~(a / 5 cm)^2 = 2e-5.
    """
    om, col = _brute_force_column(ref_cfg, V, Z0, 0, 19)
    H = hr.side_response(ref_cfg, V, Z0).response(om)[:, 0]
    assert_allclose(col, H, rtol=0, atol=1e-4 * np.abs(H).max())
    big = np.abs(H) > 2e-3 * np.abs(H).max()
    assert big.sum() == 3
    assert_allclose(col[big], H[big], rtol=1e-3)


def test_zero_frequency_limit_and_reality(ref_cfg):
    """Im H -> 0 like Omega (a finite damping c = Im H / Omega: c(1e-9), c(1e-3) and c(1e-2)
    agree to O(Omega^2 tau^2) = 1e-7, 1e-6 of max|c| asserted), and H(-conj Omega) = conj H(Omega) for complex Omega (real time
    signals), to rounding."""
    side = hr.side_response(ref_cfg, V, Z0)
    c3, c2 = (side.response(w).imag / w for w in (1e-3, 1e-2))
    assert_allclose(c3, c2, rtol=0, atol=1e-6 * np.abs(c2).max())
    assert_allclose(side.response(1e-9).imag / 1e-9, c2, rtol=0, atol=1e-6 * np.abs(c2).max())
    w = 12.0 - 0.7j
    assert_allclose(side.response(-np.conj(w)), np.conj(side.response(w)), rtol=1e-13, atol=1e-9)
    # array omega gives the stacked matrices
    ws = np.array([[0.0, 5.0], [12.0 - 0.7j, 30.0]])
    stacked = side.response(ws)
    assert stacked.shape == (2, 2, 4, 4)
    assert_allclose(stacked[1, 0], side.response(w), rtol=1e-14)


def test_single_harmonic_closed_form():
    """One SCM over a coupling M = W(s) m e^{-k z} cos(k s) (W a wide Gaussian window) against
    the closed form of a pure harmonic, per coil (DESIGN §4 generalised to Omega):

        Y(q) = -i q v / (R + i q v L),
        H(Omega) = -(k^2 m^2 / 4)[Y(k + Omega/v) + Y(-k + Omega/v)] - (k^2 m^2 / 2) Re Y(k),

    (H(0) = -dF/dz of <F> = k m^2 r/(2L), r = (k v tau)^2/(1 + (k v tau)^2)). With the
    averaging length int W^2 ds the window's ends contribute O((v tau / width)^2, 1/(k
    width)^2) ~ 1e-4: 5e-4 asserted."""
    L, R, v, k, m0, z = 1e-6, 1e-6 / 0.025, 14.0, 2 * np.pi / 0.36, 1e-6, 0.04
    h, width = 2.5e-4, 12.0
    s = np.arange(-6 * width, 6 * width, h)
    W, dW, ddW = (np.exp(-0.5 * (s / width) ** 2) * f for f in
                  (1.0, -s / width**2, (s**2 / width**4 - 1 / width**2)))
    c, sn, e = np.cos(k * s), np.sin(k * s), m0 * np.exp(-k * z)
    Ms, Mss = dW * c - k * W * sn, ddW * c - 2 * k * dW * sn - k * k * W * c   # d/ds, d2/ds2
    phi = {"x": e * Ms, "z": -k * e * W * c, "xx": e * Mss, "xz": -k * e * Ms,
           "zz": k * k * e * W * c}
    sc = hr.SampledCoupling(h=h, length=np.sum(W**2) * h, polarity=np.array([1.0]),
                            phi={n: phi[n][None] for n in hr.NAMES})
    side = hr.SideResponse(sc, v, L, R)

    def Y(q):
        return -1j * q * v / (R + 1j * q * v * L)

    e2 = k * k * e * e
    for om in (0.0, 2 * np.pi * 2.0, 2 * np.pi * 15.0 - 3.0j):
        ref = -(e2 / 4) * (Y(k + om / v) + Y(-k + om / v)) - (e2 / 2) * Y(k).real
        assert_allclose(side.response(om)[0, 0], ref, rtol=5e-4)
    r = (k * v * L / R) ** 2 / (1 + (k * v * L / R) ** 2)
    assert_allclose(side.mean_forces()["fz"][0], k * e * e * r / (2 * L), rtol=5e-4)


def test_surge_response_translation_and_speed(ref_cfg):
    """H^x (SCMs moved along x): a common static shift changes no coil-period mean (the line is
    periodic: rows of H^x(0) sum to 0; 1.2e-5 of max|H^x| measured, the O(h^2) difference of
    the filtered M_xx and the derivative of the filtered M_x; 3e-5 asserted), and a common slow
    oscillation is a speed modulation: Im sum_k H^x_lk(Omega) -> -Omega dF_l/dv (central
    difference in v of the steady forces; 4e-6 measured at 0.06 rad/s, the O(Omega^2 tau^2)
    correction and the difference step; 1e-4 asserted)."""
    side = hr.side_response(ref_cfg, V, Z0)
    Hx0 = side.response(0.0, "x").real
    assert_allclose(Hx0.sum(axis=1), 0.0, atol=3e-5 * np.abs(Hx0).max())
    dv = 1e-3
    dfdv = (hr.side_response(ref_cfg, V + dv, Z0).mean_forces()["fz"]
            - hr.side_response(ref_cfg, V - dv, Z0).mean_forces()["fz"]) / (2 * dv)
    w = 0.06
    assert_allclose(side.response(w, "x").sum(axis=1).imag / -w, dfdv, rtol=1e-4)


def test_oscillation_power_balance(ref_cfg):
    """Extra propulsion minus extra Joule loss (first-order currents and coupling products)
    equals the power the forces feed into the prescribed motion, -(Omega/2) Im a^H H a, for
    arbitrary complex heave amplitudes: 6e-6 measured (quadrature of two different integrals),
    1e-4 asserted."""
    side = hr.side_response(ref_cfg, V, Z0)
    rng = np.random.default_rng(3)
    for om in (2 * np.pi * 2.0, 2 * np.pi * 9.0):
        a = rng.normal(size=4) + 1j * rng.normal(size=4)
        p = side.oscillation_power(om, a)
        assert_allclose(p["fed_balance"], p["fed_force"], rtol=1e-4)


def test_bad_inputs_raise_config_error(ref_cfg):
    with pytest.raises(ConfigError):
        hr.response_matrix(ref_cfg, -1.0, MMF, Z0, 1.0)
    with pytest.raises(ConfigError):
        hr.response_matrix(ref_cfg, V, 0.0, Z0, 1.0)
    with pytest.raises(ConfigError):
        hr.response_matrix(ref_cfg, V, MMF, Z0[:3], 1.0)
    H = hr.response_matrix(ref_cfg, V, MMF, Z0, [0.0, 1.0])
    assert H.shape == (2, 4, 4)
    assert_allclose(H[0], I2 * hr.side_response(ref_cfg, V, Z0).response(0.0), rtol=1e-14)

"""The decoupled force-table model: interpolation kernel, Drake system, and two exact references
(a table flat in x against the mean-force model, a linear-spring table against closed form)."""

import numpy as np
import pytest
import xarray as xr

from maglev_drake.dynamics.builders import build_table_diagram
from maglev_drake.config import load_config
from maglev_drake.em.force_tables import steady_forces, table_for
from maglev_drake.studies.simulate import simulate
from maglev_drake.dynamics.table_levitation import ForceTable, TableLevitation, both_sides
from maglev_drake.dynamics.vehicle import generalized_force_from_scm, paper_kinematics, paper_state

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


@pytest.fixture(scope="module")
def tab(cfg):
    return table_for(cfg, V, MMF)


def synthetic(fz_of_z, p=0.36, nx=180, n=4):
    """Tables (scm, z, x) on the reference grid with fz = fz_of_z(z) for every SCM and x."""
    z = np.arange(0, 101, 2) * 1e-3
    x = np.arange(nx) * p / nx
    fz = np.broadcast_to(fz_of_z(z)[None, :, None], (n, len(z), nx)).copy()
    return xr.Dataset({"fz": (("scm", "z", "x"), fz), "fz_mean": (("scm", "z"), fz[..., 0])},
                      coords={"scm": np.arange(1, n + 1), "z": z, "x": x}, attrs={"pitch": p})


def test_interpolation_hits_grid_and_is_periodic(tab):
    t = ForceTable.from_dataset(tab)
    Z, X = np.meshgrid(t.z, t.x, indexing="ij")
    f = t.force(X[..., None] + 0 * t._scm, Z[..., None] + 0 * t._scm)
    np.testing.assert_allclose(np.moveaxis(f, -1, 0), t.fz, rtol=0, atol=1e-9 * abs(t.fz).max())
    xs, zs = np.full(4, 0.1234), np.full(4, 0.0411)
    np.testing.assert_allclose(t.force(xs + 7 * t.pitch, zs), t.force(xs, zs), rtol=1e-12)
    np.testing.assert_allclose(t.force(xs - 3 * t.pitch, zs), t.force(xs, zs), rtol=1e-12)


def test_interpolation_between_grid_points(cfg, tab):
    """Off-grid values against the steady-state solver itself: bicubic error < 1e-4 relative."""
    t = ForceTable.from_dataset(tab)
    x, z = np.array([0.0013, 0.2371]), np.array([0.0331, 0.0417])
    exact = (MMF * 1e3) ** 2 * steady_forces(cfg, V, z, x)["fz"]  # (z, scm, x)
    for a in range(2):
        for b in range(2):
            got = t.force(np.full(4, x[b]), np.full(4, z[a]))
            np.testing.assert_allclose(got, exact[a, :, b], rtol=1e-4)


def test_linear_table_is_exact_and_margin_reports_range():
    t = ForceTable.from_dataset(synthetic(lambda z: -2e5 * z + 30.0))
    z = np.array([0.00137, 0.0519, 0.0999, 0.1043])  # the last one is extrapolated
    np.testing.assert_allclose(t.force(np.array([0.01, 0.2, 0.3, 0.35]), z), -2e5 * z + 30.0,
                               rtol=1e-12)
    np.testing.assert_allclose(t.margin(z), [0.00137, 0.0481, 0.0001, -0.0043], atol=1e-15)
    assert t.margin(np.array([-0.001]))[0] < 0


def test_generalized_force_basis_matches_vehicle(cfg, tab):
    lev = TableLevitation(cfg.vehicle, ForceTable.from_dataset(tab), 3)
    rng = np.random.default_rng(1)
    states = np.stack([paper_state(3, z, p, x, 14.0) for z, p, x in
                       zip(rng.uniform(0.03, 0.05, 5), rng.uniform(-0.01, 0.01, 5),
                           rng.uniform(0, 5, 5))])
    r = lev(states)
    f = both_sides(r.f)
    assert f.shape == (5, 8) and np.array_equal(f[:, :4], f[:, 4:])
    tau = generalized_force_from_scm(f, paper_kinematics(states, 3), cfg.vehicle.scm_x, 3)
    np.testing.assert_allclose(r.tau, tau, rtol=1e-12, atol=1e-9)
    single = lev(states[2])  # one state, as the system calls it
    np.testing.assert_allclose(single.tau, r.tau[2], rtol=1e-14)


def test_system_ports(cfg, tab):
    diagram, h = build_table_diagram(cfg, V, MMF, tables=tab)
    ctx = diagram.CreateDefaultContext()
    pctx = h.plant.GetMyMutableContextFromRoot(ctx)
    h.plant.SetPositionsAndVelocities(pctx, paper_state(3, 0.04, 0.002, 0.1, V))
    f = diagram.GetOutputPort("scm_forces").Eval(ctx)
    z_scm = 0.04 - np.asarray(cfg.vehicle.scm_x) * np.sin(0.002)
    x_t = 0.1 + np.asarray(cfg.vehicle.scm_x) * (np.cos(0.002) - 1)
    np.testing.assert_allclose(f, np.tile(h.force.table.force(x_t, z_scm), 2), rtol=1e-12)
    np.testing.assert_allclose(diagram.GetOutputPort("range_margin").Eval(ctx),
                               np.tile(np.minimum(z_scm, 0.1 - z_scm), 2), atol=1e-15)
    h.plant.SetPositionsAndVelocities(pctx, paper_state(3, 0.0999, 0.002, 0.1, V))
    assert diagram.GetOutputPort("range_margin").Eval(ctx).min() < 0  # rear SCMs below 100 mm


def test_flat_table_reproduces_mean_force_model(cfg, tab):
    flat = tab.copy()
    flat["fz"] = tab.fz_mean.broadcast_like(tab.fz).transpose(*tab.fz.dims).copy()
    a = simulate(cfg, "table", V, MMF, 35.0, duration=2.0, tables=flat).dataset
    b = simulate(cfg, "mean", V, MMF, 35.0, duration=2.0, tables=flat).dataset
    assert a.z.max() - a.z.min() > 5e-3  # a large oscillation, so the check means something
    np.testing.assert_allclose(a.z, b.z, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.pitch, b.pitch, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.z_ddot, b.z_ddot, rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.fz_scm, b.fz_scm, rtol=1e-9)


def test_linear_spring_table_matches_closed_form(cfg):
    """F_i = -k z_i on every SCM (both sides), C.G. on the body origin: heave and pitch decouple,
    z(t) = z_eq + (z0 - z_eq) cos(w t) with w^2 = 8 k / m, and small pitch oscillates at
    w_p^2 = 2 k sum X_i^2 / J_yy (exactly J gamma'' = -k sum X_i^2 sin 2gamma)."""
    c = cfg.replace(vehicle={"cg_z": 0.0})
    veh = c.vehicle
    k = veh.mass * veh.gravity / (8 * 0.040)  # z_eq = 40 mm
    lin = synthetic(lambda z: -k * z)
    w = np.sqrt(8 * k / veh.mass)
    ds = simulate(c, "table", V, MMF, 30.0, duration=2.0, tables=lin).dataset
    t = ds.time.values
    # default integrator (RK5, 8 ms steps): errors ~1e-6 of the 10 mm amplitude
    np.testing.assert_allclose(ds.z, 0.040 - 0.010 * np.cos(w * t), rtol=0, atol=2e-8)
    np.testing.assert_allclose(ds.z_ddot, 0.010 * w**2 * np.cos(w * t), rtol=0, atol=1e-5)
    np.testing.assert_allclose(ds.fz_scm[:, 2], -k * ds.z, rtol=1e-10)
    assert abs(ds.pitch).max() < 1e-15
    g0 = 1e-3
    ds = simulate(c, "table", V, MMF, 40.0, duration=2.0, tables=lin, pitch0_mrad=1.0).dataset
    wp = np.sqrt(2 * k * np.sum(np.square(veh.scm_x)) / veh.inertia[1])
    np.testing.assert_allclose(ds.pitch, g0 * np.cos(wp * t), rtol=0, atol=1e-4 * g0)
    np.testing.assert_allclose(ds.pitch_ddot, -g0 * wp**2 * np.cos(wp * t), rtol=0,
                               atol=1e-4 * g0 * wp**2)
    np.testing.assert_allclose(ds.z, 0.040, rtol=0, atol=1e-9)


def test_six_dof_matches_three_dof(cfg, tab):
    """Equal sides: roll, yaw and y stay zero and the 6-DOF body follows the 3-DOF one. The
    integrator takes the same steps; between them dof=6 interpolates pitch by a cubic (its RPY
    rate is not a plant velocity) and dof=3 by a quintic, hence the sub-urad pitch tolerance."""
    a = simulate(cfg, "table", V, MMF, 40.0, duration=0.5, tables=tab)
    b = simulate(cfg, "table", V, MMF, 40.0, duration=0.5, dof=6, tables=tab)
    assert a.stats["steps"] == b.stats["steps"]
    a, b = a.dataset, b.dataset
    np.testing.assert_allclose(a.z, b.z, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.pitch, b.pitch, rtol=0, atol=1e-6)
    for name, tol in (("z_ddot", 5e-3), ("pitch_ddot", 5e-3), ("fz_scm", 5.0)):
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=tol)

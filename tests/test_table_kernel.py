"""The compiled table kernel against its references.

* forces and generalized forces: :class:`TableLevitation` (numpy reference, dof=3), random
  states over the tables' range, three stacked tables (one per speed), per-vehicle force factors;
  tolerance 1e-12 of the largest value (the same arithmetic in another order: round-off only);
* accelerations: :func:`planar_accelerations` and the MultibodyPlant's forward dynamics with the
  same applied force, 1e-12 (closed-form 3 x 3 solve vs LU / articulated-body algorithm);
* the quintic Hermite's second derivative (the batch's z_ddot) against
  ``scipy.interpolate.BPoly.from_derivatives``, 1e-12 of the largest value.
"""

import numpy as np
import pytest
from scipy.interpolate import BPoly

from maglev_drake.dynamics.table_kernel import TableKernel
from maglev_drake.dynamics.table_levitation import ForceTable, TableLevitation
from maglev_drake.dynamics.planar_body import planar_accelerations
from maglev_drake.em.force_tables import table_for
from maglev_drake.studies.run_loop import quintic_hermite

SPEEDS = (13.0, 14.0, 15.0)


@pytest.fixture(scope="module")
def setup(ref_cfg, ref_tables):
    tables = [ForceTable.from_dataset(table_for(ref_cfg, v, 310.0)) for v in SPEEDS]
    rng = np.random.default_rng(7)
    n = 40
    states = np.column_stack([rng.uniform(-3.0, 40.0, n), -rng.uniform(0.005, 0.095, n),
                              rng.uniform(-0.01, 0.01, n), rng.uniform(13, 15, n),
                              rng.normal(0, 0.05, n), rng.normal(0, 0.2, n)])
    return ref_cfg, tables, TableKernel(ref_cfg.vehicle, tables), states, \
        rng.integers(0, 3, n), rng.uniform(0.9, 1.1, n)


def test_forces_equal_the_numpy_reference(setup):
    cfg, tables, kernel, states, tid, scale = setup
    tau, f, z = kernel.forces(states, tid, scale)
    for k in range(len(states)):
        ref = TableLevitation(cfg.vehicle, tables[tid[k]], 3)(states[k])
        np.testing.assert_allclose(tau[k], scale[k] * ref.tau, rtol=0,
                                   atol=1e-12 * np.abs(ref.tau).max())
        np.testing.assert_allclose(f[k], ref.f[0], rtol=0, atol=1e-12 * np.abs(ref.f).max())
        np.testing.assert_allclose(z[k], ref.z_scm[0], rtol=0, atol=1e-15)


def test_accelerations_equal_the_closed_form_and_the_plant(setup):
    from pydrake.systems.framework import DiagramBuilder

    from maglev_drake.dynamics.vehicle import add_planar_vehicles, planar_state_index

    cfg, tables, kernel, states, tid, scale = setup
    xdot, _ = kernel.derivatives(states, tid, scale)
    tau, _, _ = kernel.forces(states, tid, scale)
    ref = planar_accelerations(cfg.vehicle, states, tau)
    np.testing.assert_allclose(xdot[:, 3:], ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_array_equal(xdot[:, :3], states[:, 3:])
    builder = DiagramBuilder()
    plant, handles = add_planar_vehicles(builder, cfg, 1)
    idx = planar_state_index(plant, handles)[0]
    ctx = plant.CreateDefaultContext()
    for k in range(0, len(states), 8):
        x = np.empty(6)
        x[idx] = states[k]
        plant.SetPositionsAndVelocities(ctx, x)
        gen = np.empty(3)
        gen[idx[3:] - 3] = tau[k]
        plant.get_applied_generalized_force_input_port().FixValue(ctx, gen)
        acc = plant.EvalTimeDerivatives(ctx).CopyToVector()[idx[3:]]
        np.testing.assert_allclose(xdot[k, 3:], acc, rtol=0, atol=1e-12 * np.abs(acc).max())


def test_stacked_tables_must_share_their_grids(setup):
    cfg, tables, *_ = setup
    t = tables[0]
    other = ForceTable(t.z[:-1], t.x, t.fz[:, :-1], t.pitch)
    with pytest.raises(ValueError, match="share"):
        TableKernel(cfg.vehicle, [t, other])


def test_quintic_second_derivative_equals_bpoly():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.5, 1.5, 20))
    y, dy, d2y = rng.normal(size=(3, 20, 4))
    tt = np.linspace(t[0], t[-1], 777)
    bp = BPoly.from_derivatives(t, np.stack([y, dy, d2y], axis=1))
    for order, ref in ((0, bp(tt)), (2, bp.derivative(2)(tt))):
        np.testing.assert_allclose(quintic_hermite(t, y, dy, d2y, tt, order), ref, rtol=0,
                                   atol=1e-12 * np.abs(ref).max())

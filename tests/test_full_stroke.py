"""Full stroke of the coupled model (DESIGN §9): the coupling table through the null plane and
above it, and a vehicle released above the null plane."""

import numpy as np
import pytest

from maglev_drake.config import ConfigError, load_config
from maglev_drake.em.coupled_model import (coupled_model, coupling_table, evaluate,
                                           steady_currents)
from maglev_drake.em.coil_window import stroke
from maglev_drake.studies.simulate import check_run, simulate

CFG = load_config(None)
V, MMF = 14.0, 310.0


def test_stroke_covers_the_issue_range_within_the_coil_wall():
    m = coupled_model(CFG, MMF)
    lo, hi = stroke(m.par)
    wall = m.par.loop_zc + 0.5 * m.par.loop_h
    assert lo <= -0.100 and hi >= 0.120 and -wall <= lo and hi <= wall
    assert coupling_table(m.par, m.cut, m.n_slots).z_range == (lo, hi)


def _steady_fz(m, table, z):
    """Total steady F_z of one side (paper sign) with all SCMs at height z, over one pitch of x
    (the mean removes the coil-passing ripple)."""
    out = []
    for x in np.linspace(0.0, m.par.pitch, 3, endpoint=False):
        i = steady_currents(m, CFG, V, z, x=x)
        out.append(evaluate(m, table, i, x, z, 0.0, V, 0.0, 0.0).fz.sum())
    return np.mean(out)


def test_steady_force_is_odd_smooth_and_changes_sign_at_the_null_plane():
    """M_8 is odd about the null plane (equal loops), so the steady currents and the force are
    too: F(-z) = -F(z), F(0) = 0, lift (F < 0) below the plane and a push down above it; the
    curve through z = 0 is smooth (a cubic fits 11 points over +-10 mm to 1e-3 of its range;
    the linear stiffness dominates there). Tolerance 1e-6 of the force scale: the table's
    interpolation error is < 1e-5 of the peak coupling, typically 1e-7."""
    m = coupled_model(CFG, MMF)
    table = coupling_table(m.par, m.cut, m.n_slots)
    z = np.linspace(-0.010, 0.010, 11)
    f = np.array([_steady_fz(m, table, zz) for zz in z])
    scale = np.abs(f).max()
    assert scale > 1e3                                      # kN: a real force
    np.testing.assert_allclose(f, -f[::-1], rtol=0, atol=1e-6 * scale)
    assert abs(f[5]) < 1e-6 * scale
    assert np.all(f[z > 0] < 0) and np.all(f[z < 0] > 0)
    fit = np.polyval(np.polyfit(z, f, 3), z)
    assert np.abs(fit - f).max() < 1e-3 * scale
    assert np.all(np.diff(f) < 0)                           # monotone: restoring everywhere


def test_released_above_the_null_plane_is_pushed_down_faster_than_g():
    """20 mm above the null plane (z = -20 mm) with steady currents: z_ddot(0) > g (down +),
    so the magnets push down, not only gravity; the run goes on below the old 0 mm limit."""
    r = simulate(CFG, "coupled", V, MMF, -20.0, duration=0.05)
    ds = r.dataset
    g = CFG.vehicle.gravity
    assert ds.z.values[0] == pytest.approx(-0.020, abs=1e-12)
    assert ds.z_ddot.values[0] > 1.2 * g
    assert ds.fz_scm.values[0].sum() > 0                    # paper sign: down
    assert r.status == "ok" and ds.z.values[-1] > ds.z.values[0]


def test_z0_outside_the_stroke_is_refused():
    lo, hi = stroke(coupled_model(CFG, MMF).par)
    check_run(CFG, "coupled", V, MMF, -20.0, 1.0, 3)        # accepted now
    for z0 in (1e3 * lo - 1, 1e3 * hi + 1, float("nan")):
        with pytest.raises(ConfigError, match="stroke") as e:
            check_run(CFG, "coupled", V, MMF, z0, 1.0, 3, names={"z0_mm": "--z0-mm"})
        assert e.value.key == "--z0-mm"
    with pytest.raises(ConfigError):                        # the table model keeps its grid
        check_run(CFG, "table", V, MMF, -20.0, 1.0, 3)

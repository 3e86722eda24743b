"""Quench and guideway-irregularity scenarios: input parsing, the quench current programme,
exact equivalences (a uniform coil offset = a shifted vehicle; before t_q a quench run is the
plain run), and the force of a fully quenched SCM vanishing."""

import math

import numpy as np
import pytest

from maglev_drake.config import ConfigError, load_config
from maglev_drake.dynamics.systems.quench_source import QuenchSource
from maglev_drake.em.coil_offsets import OffsetProfile
from maglev_drake.studies import scenarios
from maglev_drake.studies.simulate import simulate


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


def test_parsing_and_bad_input():
    assert scenarios.parse_quench("2:1.5", 4) == scenarios.Quench(2, 1.5, 0.5)
    assert scenarios.parse_quench("4:0:2", 4) == scenarios.Quench(4, 0.0, 2.0)
    for bad in ("5:1", "0:1", "1", "1:x", "1:1:0", "1:-1", "1:1:1:1", "1:nan"):
        with pytest.raises(ConfigError):
            scenarios.parse_quench(bad, 4)
    a = scenarios.parse_offsets("1.5:7", 1000)
    assert a.shape == (1000,) and abs(a.std() - 1.5e-3) < 0.1e-3   # 1000 draws: ~2 % of sigma
    np.testing.assert_array_equal(a, scenarios.parse_offsets("1.5:7", 1000))
    assert not np.array_equal(a, scenarios.parse_offsets("1.5:8", 1000))
    for bad in ("-1", "x", "1:-2", "1:2:3", "30"):
        with pytest.raises(ConfigError):
            scenarios.parse_offsets(bad, 10)


def test_read_offsets_csv(tmp_path):
    p = tmp_path / "off.csv"
    p.write_text("offset_mm\n1.0\n-2.5\n0.5\n")
    np.testing.assert_allclose(scenarios.read_offsets(p, 5), [1e-3, -2.5e-3, 0.5e-3, 0, 0])
    p.write_text("1\nabc\n")
    with pytest.raises(ConfigError):
        scenarios.read_offsets(p, 5)
    with pytest.raises(ConfigError):
        scenarios.read_offsets(tmp_path / "missing.csv", 5)


def test_quench_source_programme():
    src = QuenchSource([310.0, -310.0, 310.0, -310.0], scm=2, t_q=1.0, tau=0.5)
    ctx = src.CreateDefaultContext()
    for t, expect in ((0.5, -310.0), (1.0, -310.0), (2.0, -310.0 * math.exp(-2.0))):
        ctx.SetTime(t)
        out = src.get_output_port(0).Eval(ctx)
        assert out[1] == pytest.approx(expect, rel=1e-14)
        assert out[5] == pytest.approx(0.0 if t < 1.0 else -expect / 0.5, rel=1e-14)
        assert list(out[[0, 2, 3]]) == [310.0, 310.0, -310.0] and not out[[4, 6, 7]].any()


def test_vectorised_programme_equals_the_port():
    src = QuenchSource([310.0, -310.0, 310.0, -310.0], scm=4, t_q=0.2, tau=0.1)
    ctx = src.CreateDefaultContext()
    t = np.array([0.0, 0.1999, 0.2, 0.35, 1.0])
    rows = []
    for tt in t:
        ctx.SetTime(tt)
        rows.append(src.get_output_port(0).Eval(ctx))
    np.testing.assert_allclose(src.inputs(t), rows, rtol=1e-15)


def test_offset_profile_interpolates_between_coils():
    prof = OffsetProfile([0.0, 1e-3, -1e-3], x_first=-0.5, pitch=0.36)
    np.testing.assert_allclose(prof(np.array([-0.5, -0.32, -0.14, 0.04, 1.0])),
                               [0.0, 0.5e-3, 1e-3, 0.0, -1e-3], atol=1e-15)


def test_uniform_offset_is_a_shifted_vehicle_table_model(cfg):
    """The table model with every coil 3 mm lower (paper z down) is the perfect-line vehicle
    started 3 mm higher, shifted by 3 mm: exact (same equations, rounding only)."""
    n = scenarios.line_coils(cfg)[1]
    d = 0.003
    a = simulate(cfg, "table", 14.0, 310.0, 40.0, duration=0.5, coil_offsets=np.full(n, d))
    b = simulate(cfg, "table", 14.0, 310.0, 37.0, duration=0.5)
    np.testing.assert_allclose(a.dataset.z.values - d, b.dataset.z.values, atol=1e-12)
    np.testing.assert_allclose(a.dataset.pitch.values, b.dataset.pitch.values, atol=1e-12)


def test_quench_run(cfg):
    """Before t_q the quench run is the plain coupled run to rounding; once SCM pair 2 has lost
    its current (tau = 5 ms, 40 tau later) the force on it is gone: F_k = I_k sum_j i_j dM_jk."""
    q = scenarios.Quench(2, 0.1, 0.005)
    a = simulate(cfg, "coupled", 14.0, 310.0, 40.0, duration=0.3, quench=q)
    b = simulate(cfg, "coupled", 14.0, 310.0, 40.0, duration=0.3)
    assert a.status in ("ok", "touchdown") and b.status == "ok"
    before = a.dataset.time.values < 0.1 - 0.005  # the step straddling t_q sees the kink
    n = int(before.sum())
    np.testing.assert_allclose(a.dataset.z.values[:n], b.dataset.z.values[:n], atol=1e-13)
    t_end = float(a.dataset.time[-1])
    assert t_end > 0.1 + 20 * q.tau
    f0 = abs(b.dataset.fz_scm.values[0, 1])
    decay = math.exp(-(t_end - q.t_q) / q.tau)
    assert abs(a.dataset.fz_scm.values[-1, 1]) <= 2 * decay * f0     # F_k is linear in I_k
    assert abs(a.dataset.fz_scm.values[-1, 5]) <= 2 * decay * f0     # the right-hand twin
    # the recorded accelerations come from the recorded forces: they must be the second
    # derivative of the recorded z also after t_q (central differences at 2000 Hz: the 78 Hz
    # harmonic is off by (w h)^2/12 = 0.5 %; a recording with the unquenched currents would be
    # off by ~2 |F_2| / m ~ 2 m/s^2)
    z, zdd = a.dataset.z.values, a.dataset.z_ddot.values
    fd = (z[2:] - 2 * z[1:-1] + z[:-2]) * 2000.0 ** 2
    late = a.dataset.time.values[1:-1] > q.t_q + 0.01
    # the quenched car lands on its wheels: the fixed 5 ms step straddling a contact change
    # integrates across the kink of the wheel force, so its interpolant is not the solution
    # there; samples within a step of a change are left out
    t = a.dataset.time.values
    changes = t[np.flatnonzero(np.diff((a.dataset.wheel_force.values > 0).astype(int)))]
    far = np.all(np.abs(t[1:-1, None] - changes[None, :]) > 0.0075, axis=1)
    late &= far
    np.testing.assert_allclose(zdd[1:-1][late], fd[late], atol=0.02 * np.abs(zdd).max())
    m = scenarios.quench_metrics(a.dataset, 0.1, settle_s=0.05)
    assert m["peak_heave_excursion_m"] > 0 and m["peak_drag_change_n"] != 0
    with pytest.raises(ConfigError):
        simulate(cfg, "table", 14.0, 310.0, 40.0, duration=0.1, quench=q)


@pytest.mark.parametrize("argv", [["--quench", "9:1"], ["--coil-offsets-mm", "abc"],
                                  ["--coil-offsets", "/nonexistent.csv"],
                                  ["--coil-offsets-mm", "1", "--coil-offsets", "x.csv"]])
def test_cli_scenario_flags_bad_input_exit_2(argv, capsys):
    from maglev_drake.cli import main

    assert main(["simulate", "--model", "coupled", "--duration", "0.1", *argv]) == 2
    assert "--" in capsys.readouterr().err


def test_quench_trim_says_why_there_is_none(cfg):
    """Without a trim the reason is a few words of physics, not the solver's message: at 310 kAt
    the front-middle pair's loss leaves less lift than the weight at every level height (checked
    here on the mean-force curves directly), the front pair's a pitch moment nothing balances."""
    from maglev_drake.dynamics.mean_levitation import curves_for

    c = curves_for(cfg, 14.0, 310.0)
    weight = cfg.vehicle.mass * cfg.vehicle.gravity
    lift = [-2.0 * np.delete(c.force(np.full(4, z)), 1).sum() for z in c.z]
    assert max(lift) < weight
    r2 = scenarios.quench_trim(cfg, 14.0, 310.0, 2)
    assert r2["z_eq_m"] is None and "under the weight" in r2["reason"]
    r1 = scenarios.quench_trim(cfg, 14.0, 310.0, 1)
    assert r1["z_eq_m"] is None and "moment without SCM 1" in r1["reason"]
    for r in (r1, r2):
        assert len(r["reason"]) < 120 and "iteration" not in r["reason"]

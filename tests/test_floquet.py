"""Floquet modes of the coupled Drake model against its own free vibration; skyhook dampers.

The Floquet route (monodromy of one coil period by finite differences through the Simulator,
about the Newton-shot periodic orbit) and the free vibration (a long nonlinear run from the
kicked orbit, sampled once per coil period, matrix-pencil fit) share only the diagram: one is
an eigen-decomposition of a one-period Jacobian, the other a fit of hundreds of periods.
"""

import json

import numpy as np
import pytest
from conftest import run_cli

from maglev_drake.studies.floquet import floquet_modes
from maglev_drake.studies.free_vibration import free_vibration

# Skyhook c per SCM position and side (N s/m), see test_skyhook_cures_the_growing_beat.
C_CURE = 450.0
# (v, MMF, expected sign of sigma of both modes, free-vibration seconds). 9.5 m/s: both modes
# decay (below ~10 m/s the current lag damps them); 14 m/s (the paper's point) and 20 m/s: both
# grow (at 20 m/s, 8 RK5 steps of 2.25 ms per coil period, 8 s keep the test short).
POINTS = [(9.5, 310.0, -1, 10.0), (14.0, 310.0, +1, 10.0), (20.0, 310.0, +1, 8.0)]


@pytest.mark.slow
@pytest.mark.parametrize("v, mmf, sign, duration", POINTS)
def test_floquet_matches_free_vibration(ref_cfg, v, mmf, sign, duration):
    """Frequencies within 1 %, growth rates within 10 % (issue 8, item 3). The free vibration
    runs 8-10 s here (20 s in bench/bench_floquet.py, which agree to 5e-5 in f and 1e-3 in
    sigma) to keep the suite short: sampled once per coil period that is 260-440 samples and
    13-23 modal periods, plenty for the pencil."""
    fl = floquet_modes(ref_cfg, v, mmf)
    fv = free_vibration(ref_cfg, v, mmf, duration=duration, floquet=fl)
    assert len(fl.modes) == 2 and len(fv.modes) == 2
    for a, b in zip(fl.modes, fv.modes):
        assert np.sign(a["sigma_per_s"]) == sign
        assert abs(b["f_hz"] / a["f_hz"] - 1) < 0.01
        assert abs(b["sigma_per_s"] / a["sigma_per_s"] - 1) < 0.10
    # the two trivial multipliers (phase along the orbit, longitudinal momentum) are 1
    mu = np.linalg.eigvals(fl.monodromy)
    assert np.sum(np.abs(mu - 1) < 1e-4) == 2


def test_skyhook_power_and_generalized_force(ref_cfg):
    """J^T F of the damper forces against their power (virtual power: Q . v = sum f_k z_dot_k
    for any state), and the heave sum -2 n c z_dot for a pure heave rate, dof 3 and 6."""
    from maglev_drake.dynamics.systems.skyhook_damper_system import skyhook_forces

    veh, c = ref_cfg.vehicle, 1234.0
    rng = np.random.default_rng(1)
    for dof, n in ((3, 6), (6, 12)):
        for _ in range(5):
            state = rng.normal(0.0, 0.05, n)
            f, tau, power = skyhook_forces(state, veh, c, dof)
            v = state[n // 2:]  # generalized velocities (dof=6: [w_W, v_WBo])
            np.testing.assert_allclose(tau @ v, -power, rtol=1e-12)
            assert power > 0
    heave = np.zeros(6)
    heave[1], heave[4] = -0.04, -0.01      # Drake z up: z_paper = 0.04 m, z_dot_paper = 0.01
    f, tau, power = skyhook_forces(heave, veh, c, 3)
    np.testing.assert_allclose(f, -c * 0.01)
    np.testing.assert_allclose(tau[1], 2 * len(veh.scm_x) * c * 0.01)  # Drake +z: up
    np.testing.assert_allclose(power, 2 * len(veh.scm_x) * c * 0.01 ** 2)


def test_skyhook_3dof_port_equals_the_general_path(ref_cfg):
    """The float dof=3 generalized_force port (closed form, the run's fast path) equals
    skyhook_forces' general J^T F to round-off (1e-12 of its largest entry) on random states;
    the AutoDiff system (linearisation) keeps the general path."""
    from maglev_drake.dynamics.systems.skyhook_damper_system import (SkyhookDamperSystem,
                                                                      skyhook_forces)

    veh, c = ref_cfg.vehicle, 777.0
    system = SkyhookDamperSystem(veh, c, 3)
    ctx = system.CreateDefaultContext()
    rng = np.random.default_rng(7)
    for _ in range(10):
        state = rng.normal(0.0, [1.0, 0.05, 0.01, 14.0, 0.05, 0.05])
        system.get_input_port(0).FixValue(ctx, state)
        got = system.GetOutputPort("generalized_force").Eval(ctx)
        ref = skyhook_forces(state, veh, c, 3)[1]
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_zero_damping_leaves_the_coupled_diagram_unchanged(ref_cfg):
    from maglev_drake.dynamics.builders import build_coupled_diagram

    d0, h0 = build_coupled_diagram(ref_cfg, 14.0, 310.0)
    d1, h1 = build_coupled_diagram(ref_cfg, 14.0, 310.0, damping=500.0)
    names0 = sorted(s.get_name() for s in d0.GetSystems())
    # the SCM-current source feeds the coils' scm_currents input (constant by default)
    assert names0 == ["coil_currents", "plant", "scm_currents"] and h0.damper is None
    assert sorted(s.get_name() for s in d1.GetSystems()) == sorted(
        names0 + ["skyhook_damper", "generalized_force_sum"])
    assert d1.HasOutputPort("damper_power") and not d0.HasOutputPort("damper_power")


@pytest.mark.slow
def test_skyhook_cures_the_growing_beat(ref_cfg):
    """With C_CURE (the smallest c giving zeta >= 2 % for both modes at 14 m/s, 310 kAt, from
    bench/bench_floquet.py, rounded up) both modes decay in the Floquet analysis and in the
    free vibration, within 1 % / 10 % of each other."""
    fl = floquet_modes(ref_cfg, 14.0, 310.0, damping=C_CURE)
    assert all(m["zeta"] >= 0.02 for m in fl.modes)
    fv = free_vibration(ref_cfg, 14.0, 310.0, C_CURE, duration=6.0, floquet=fl)
    for a, b in zip(fl.modes, fv.modes):
        assert b["sigma_per_s"] < 0
        assert abs(b["f_hz"] / a["f_hz"] - 1) < 0.01
        assert abs(b["sigma_per_s"] / a["sigma_per_s"] - 1) < 0.10


_cli = run_cli


@pytest.mark.slow
def test_cli_modes_coupled_json():
    r = _cli("modes", "--model", "coupled", "--v", "14", "--mmf", "310", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    json.dumps(out, allow_nan=False)
    assert [m["mode"] for m in out["modes"]] == [1, 2]
    for m in out["modes"]:
        assert set(m) >= {"mode", "f_hz", "sigma_per_s", "zeta", "shape"}
    assert set(out["trim"]) >= {"z_m", "pitch_rad"}


@pytest.mark.slow
def test_cli_modes_coupled_without_levitation(capsys):
    """Below the levitation speed (5 m/s: the weight exceeds the lift at every height) the
    modes are null, as in `stability`."""
    from maglev_drake.cli import main

    assert main(["modes", "--model", "coupled", "--v", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["levitates"] is False and [m["f_hz"] for m in out["modes"]] == [None, None]


@pytest.mark.parametrize("args, key", [
    (("modes", "--damping", "100"), "damping"),
    (("modes", "--model", "coupled", "--damping", "-1"), "damping"),
    (("simulate", "--model", "table", "--damping", "100"), "damping"),
    (("simulate", "--model", "coupled", "--damping", "nan"), "damping"),
])
def test_cli_rejects_bad_damping(args, key, capsys):
    from maglev_drake.cli import main

    assert main(list(args)) == 2
    err = capsys.readouterr()
    assert key in err.err and err.out == ""


@pytest.mark.slow
def test_floquet_6dof_body_gives_the_3dof_modes(ref_cfg):
    """The floating body on guide-wheel bushings (dof=6) and the joint chain (dof=3) are two
    Drake mechanisms of the same vertical-plane motion: the symmetric forces leave y, roll and
    yaw at rest, so the heave-pitch exponents agree (1e-6 relative; ~1e-10 measured)."""
    a = floquet_modes(ref_cfg, 14.0, 310.0, dof=3)
    b = floquet_modes(ref_cfg, 14.0, 310.0, dof=6)
    for ma, mb in zip(a.modes, b.modes):
        np.testing.assert_allclose([mb["f_hz"], mb["sigma_per_s"]],
                                   [ma["f_hz"], ma["sigma_per_s"]], rtol=1e-6)


@pytest.mark.slow
def test_simulate_with_skyhook_decays_and_reports_power(ref_cfg):
    """`simulate --model coupled --damping C` from z(0) = 40 mm: without dampers this beat grows
    (envelope +0.17 1/s, README); with C_CURE (sigma -0.29, -0.43 1/s) the swing of z in the
    fourth second is expected at exp(-0.29 * 3) ~ 0.42 of the first one or less; < 0.6
    asserted. The damper power is the absorbed c sum z_dot_k^2 >= 0."""
    from maglev_drake.studies.simulate import run_summary, simulate

    run = simulate(ref_cfg, "coupled", 14.0, 310.0, 40.0, 4.0, damping=C_CURE)
    assert run.status == "ok"
    z = run.dataset["z"]
    first, last = (z.sel(time=slice(a, a + 1.0)).values for a in (0.0, 3.0))
    assert np.ptp(last) < 0.6 * np.ptp(first)
    s = run_summary(run)
    assert s["damping_ns_per_m"] == C_CURE and s["damper_power_peak_w"] > 0
    assert float(run.dataset["damper_power"].min()) >= 0


def test_skyhook_autodiff_damping_matrix(ref_cfg):
    """The system converts to AutoDiffXd (so a diagram with it can be linearised); its velocity
    Jacobian is the closed-form damping matrix of 2 n dampers: d Q_z / d z_dot = -2 n c,
    d Q_pitch / d pitch_dot = -2 c cos^2(pitch) sum X_k^2 (Drake axes; 1e-12)."""
    from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

    from maglev_drake.dynamics.systems.skyhook_damper_system import SkyhookDamperSystem

    veh, c = ref_cfg.vehicle, 1000.0
    ad = SkyhookDamperSystem(veh, c, 3).ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    x = np.array([0.0, -0.04, 0.002, 14.0, -0.01, 0.02])
    ad.get_input_port(0).FixValue(ctx, InitializeAutoDiff(x).ravel())
    grad = ExtractGradient(ad.GetOutputPort("generalized_force").Eval(ctx))
    X = np.asarray(veh.scm_x)
    np.testing.assert_allclose(grad[1, 4], -2 * len(X) * c, rtol=1e-12)
    np.testing.assert_allclose(grad[2, 5], -2 * c * np.cos(0.002) ** 2 * np.sum(X ** 2),
                               rtol=1e-12)

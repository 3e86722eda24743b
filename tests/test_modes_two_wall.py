"""Modes of the 6-DOF vehicle from both walls (issue 22 item 3).

``modes --dof 6 --model coupled`` runs the Floquet analysis of the two-wall Drake diagram
(:func:`maglev_drake.studies.lateral_floquet.two_wall_modes`); ``stability --dof 6`` runs the
moving-frame quasi-static route (:mod:`maglev_drake.studies.lateral_stability`). The two share
the coupling closed form and the circuit equations, not their solution (one integrates the
nonlinear Drake model over a period, the other solves det(-Omega^2 M + K(Omega)) = 0).
Cross-connected coils without guide wheels: the one-side model has no sway or roll stiffness
there (it ended in a singular matrix), so only the two walls can give these modes.
"""

import json

import pytest

from tests.conftest import run_cli

CROSS = "[ground]\ncross_connected = true\n[guide_wheels]\nenabled = false\n"


@pytest.fixture
def cross_toml(tmp_path):
    path = tmp_path / "CROSS.toml"
    path.write_text(CROSS)
    return path


@pytest.mark.slow
def test_coupled_six_dof_modes_equal_quasi_static(cross_toml):
    """All five modes named once; each frequency within 1 % of ``stability --dof 6``.

    Tolerance: measured 5e-4 relative (sway, 2026-12-22), the three-way lateral test's
    agreement; 1 % is the issue's bound and leaves room for the fixed RK5 step (8 per period)
    and the finite-difference monodromy, far below any physical change (cross-connection
    triples the sway stiffness). The growth rates agree to 5 % or 0.01 1/s as in that test."""
    args = ("--dof", "6", "--v", "30", "--mmf", "310", "--config", cross_toml, "--json")
    fl = run_cli("modes", "--model", "coupled", *args)
    qs = run_cli("stability", *args)
    assert fl.returncode == 0 and qs.returncode == 0, fl.stderr + qs.stderr
    fl_modes = {m["name"]: m for m in json.loads(fl.stdout)["modes"]}
    qs_modes = {m["name"]: m for m in json.loads(qs.stdout)["modes"]}
    assert sorted(fl_modes) == sorted(qs_modes) == ["heave", "pitch", "roll", "sway", "yaw"]
    for name, a in qs_modes.items():
        b = fl_modes[name]
        assert abs(b["f_hz"] / a["f_hz"] - 1) < 0.01, (name, a, b)
        assert abs(b["sigma_per_s"] - a["sigma_per_s"]) < max(0.05 * abs(a["sigma_per_s"]), 0.01)


def test_coupled_six_dof_refuses_skyhook(cross_toml):
    """The two-wall diagram has no skyhook dampers: one line naming --damping, exit 2."""
    r = run_cli("modes", "--model", "coupled", "--dof", "6", "--damping", "100")
    assert r.returncode == 2 and "--damping" in r.stderr and r.stderr.count("\n") == 1


def test_coupled_six_dof_without_levitation():
    """Below the lift-off speed there is no orbit: exit 0, ``levitates`` false, no modes."""
    r = run_cli("modes", "--model", "coupled", "--dof", "6", "--v", "5", "--json")
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["levitates"] is False and out["modes"] == []

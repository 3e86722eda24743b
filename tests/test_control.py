"""Active damping in the loop (issue 26): [control] validation and rules, the loop's closed
forms against independent oracles, closed-loop modes and the controller in time."""

import json

import numpy as np
import pytest
import scipy.linalg
from conftest import run_cli
from numpy.testing import assert_allclose

from maglev_drake.config import ConfigError
from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.studies import stability as st
from maglev_drake.vehicle_model import describe

MMF = 310.0


def _ctrl(cfg, **keys):
    return cfg.replace(control={"enabled": True, **keys})


# ------------------------------------------------------------------ config and rules

@pytest.mark.parametrize("key, value", [("kind", "pid"), ("where", "wheel"),
                                        ("bandwidth_hz", 0.0), ("delay", 0.1),
                                        ("sky_gain", -1.0), ("force_limit", 0.0),
                                        ("sample_rate", 5.0), ("kind", 3)])
def test_bad_control_keys_name_the_key(ref_cfg, key, value):
    with pytest.raises(ConfigError) as e:
        _ctrl(ref_cfg, **{key: value})
    assert f"control.{key}" in str(e.value)


def test_disabled_control_leaves_digest(ref_cfg):
    """A disabled [control] changes no result, so no cache key: the digest is the reference's
    whatever its other keys; enabling it changes the digest."""
    off = ref_cfg.replace(control={"sky_gain": 10.0})
    assert off.digest() == ref_cfg.digest()
    assert _ctrl(ref_cfg).digest() != ref_cfg.digest()


@pytest.mark.parametrize("route, cfg_keys, engine, option", [
    ("sweep", {"kind": "lqg", "sensors": "simulated"}, "compiled", "control.sensors"),
    ("montecarlo", {"kind": "lqg", "sensors": "simulated"}, "compiled", "control.sensors"),
    ("design", {"sensors": "simulated"}, "compiled", "control.sensors"),
    ("stability", {"where": "bogie"}, "drake", "control.where"),
])
def test_rules_refuse_what_is_not_served(ref_cfg, route, cfg_keys, engine, option):
    with pytest.raises(ConfigError) as e:
        describe(_ctrl(ref_cfg, **cfg_keys), engine=engine).require(route)
    assert str(e.value).startswith(f"invalid value {option} =")


@pytest.mark.parametrize("route", ["sweep", "design", "montecarlo", "simulate"])
def test_lqg_is_served_on_the_drake_engine(ref_cfg, route):
    assert describe(_ctrl(ref_cfg, kind="lqg"), engine="drake").require(route)


def test_cli_refuses_simulated_sensors_on_the_compiled_sweep_in_one_line(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[control]\nenabled = true\nkind = "lqg"\nsensors = "simulated"\n')
    r = run_cli("sweep", "--config", path, "--model", "coupled", "--duration", "0.1", "--out",
                tmp_path / "sweep")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "control.sensors" in r.stderr


# ------------------------------------------------------------------ closed forms

def test_kalman_closed_form_matches_riccati(ref_cfg):
    """The double integrator's steady Kalman filter (accelerometer input, gap measurement):
    gains and P_vv in closed form against scipy's algebraic Riccati solution (1e-6: the
    Schur solver loses ~8 digits on weights q, r ten decades apart; 2e-8 measured)."""
    law = ControlLaw(_ctrl(ref_cfg))
    A, C = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0]])
    P = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, law.q]), np.array([[law.r]]))
    l1, l2, pvv = law.kalman()
    assert_allclose(P @ C.T / law.r, [[l1], [l2]], rtol=1e-6)
    assert_allclose(P[1, 1], pvv, rtol=1e-6)


def test_equal_bogie_gains_are_the_passive_damper(ref_cfg):
    """u_b = c z_dot_att - c z_dot_b = -c d_dot_b: with an ideal loop (G = 1) the bogie
    actuators' K_c / (i Omega) is the suspension's damper matrix C_s of c_z = c (exact)."""
    c = 2.0e3
    cfg = _ctrl(ref_cfg.replace(suspension={"enabled": True, "c_z": c}), sky_gain=c,
                ground_gain=c)
    sv, law = SuspendedVehicle(cfg), ControlLaw(cfg)
    q = sv.from_rigid(0.04, -2e-3)
    A, S = law.rows(sv.scm_maps(q)[0], sv, q)
    assert law.site == "bogie"
    assert_allclose(2 * A.T @ S, sv.spring_matrices(q)[1], rtol=1e-12, atol=1e-9)


def test_ideal_loop_is_the_ideal_skyhook(ref_cfg):
    """With the fastest actuator, no delay and the fastest sampling the loop's G -> 1 and the
    modes tend to those of ``--damping c``: the difference is first order in Omega T
    (T = 1/w_a + tau = 2.1e-5 s, Omega T ~ 4e-4); asserted within 2 Omega T of each Omega."""
    c = 1500.0
    cfg = _ctrl(ref_cfg, sky_gain=c, bandwidth_hz=1e4, delay=0.0, sample_rate=1e5)
    law = ControlLaw(cfg)
    tr = st.coupled_trim(ref_cfg, 20.0, MMF)
    ideal = st.modes_at(ref_cfg, tr, damping=c)
    loop = st.modes_at(cfg, tr)
    for a, b in zip(ideal, loop):
        wa, wb = complex(*a["omega"]), complex(*b["omega"])
        assert abs(wa - wb) <= 2 * abs(wa) * abs(wa) * law.lag
    assert abs(law.response(2 * np.pi * 2.0) - 1) < 1e-3


def test_zero_gain_gives_the_open_loop_modes(ref_cfg):
    """K_c = 0 at zero gains: the closed-loop modes are the open loop's (1e-12)."""
    tr = st.coupled_trim(ref_cfg, 14.0, MMF)
    open_ = st.modes_at(ref_cfg, tr)
    zero = st.modes_at(_ctrl(ref_cfg, sky_gain=0.0), tr)
    assert_allclose([m["omega"] for m in zero], [m["omega"] for m in open_], rtol=1e-12)


def test_steady_actuator_force_acts_like_the_skyhook(ref_cfg):
    """At the lag's fixed point (f_k = -c z_dot_k, unclipped) the controller's generalized
    force equals the ideal skyhook's (round-off): the same sign conventions and lever arms."""
    from maglev_drake.dynamics.systems.control_system import control_outputs, control_rates
    from maglev_drake.dynamics.systems.skyhook_damper_system import skyhook_forces

    cfg = _ctrl(ref_cfg, sky_gain=900.0)
    state = np.array([3.0, -0.04, 2e-3, 14.0, 0.05, -0.03])
    law = ControlLaw(cfg)
    _, zd = control_rates(np.zeros(4), state, cfg.vehicle, law)
    f = -law.sky * zd
    rate, _ = control_rates(f, state, cfg.vehicle, law)
    tau, f2, power = control_outputs(f, state, cfg.vehicle, law.limit)
    _, tau_s, absorbed = skyhook_forces(state, cfg.vehicle, 900.0, 3)
    assert_allclose(rate, 0.0, atol=1e-12)
    assert_allclose(tau, tau_s, rtol=1e-12)
    assert_allclose(-power, absorbed, rtol=1e-12)


def test_float_closed_form_equals_the_general_path(ref_cfg):
    """The Drake system's float path (closed form) against the array-generic one, on a state
    and forces partly beyond the limit (round-off)."""
    from maglev_drake.dynamics.systems.control_system import (
        control_outputs, control_rates, fast_generalized_force, fast_rate)

    cfg = _ctrl(ref_cfg, force_limit=50.0)
    law = ControlLaw(cfg)
    state = np.array([3.0, -0.04, 2e-3, 14.0, 0.05, -0.03])
    f = np.array([-80.0, 10.0, 49.0, 60.0])
    X = list(cfg.vehicle.scm_x)
    rate = fast_rate(f.tolist(), state.tolist(), X, law)
    tau = fast_generalized_force(f.tolist(), state.tolist(), X, law.limit)
    assert_allclose(rate, control_rates(f, state, cfg.vehicle, law)[0], rtol=1e-12)
    assert_allclose(tau, control_outputs(f, state, cfg.vehicle, law.limit)[0], rtol=1e-12,
                    atol=1e-12)


@pytest.mark.slow
def test_closed_loop_floquet_agrees_with_the_moving_frame(ref_cfg, monkeypatch):
    """Floquet of the closed-loop Drake diagram (its state holds the actuator forces) against
    det(-Omega^2 M + K(Omega) + K_c(Omega)) = 0 with the Drake system's loop (the lumped lag,
    ControlLaw.lumped_response) at 20 m/s, c = 1500 N s/m: f and sigma within 1e-4 relative
    (measured 1e-5; the open loop's agreement, tests/test_three_way_modes.py, is 8e-4). With
    the exact delay the moving frame's sigma is 0.4 % larger (|G| 0.26 % above the lag's)."""
    from maglev_drake.studies.floquet import floquet_modes

    cfg = _ctrl(ref_cfg, sky_gain=1500.0)
    fl = floquet_modes(cfg, 20.0, MMF)
    assert fl.period_map.n_control == len(cfg.vehicle.scm_x)
    monkeypatch.setattr(ControlLaw, "response", ControlLaw.lumped_response)
    for a, b in zip(st.harmonic_modes(cfg, 20.0, MMF), fl.modes):
        assert abs(a["f_hz"] / b["f_hz"] - 1) < 1e-4
        assert abs(a["sigma_per_s"] / b["sigma_per_s"] - 1) < 1e-4
        assert b["zeta"] > 0.09


@pytest.mark.slow
def test_modes_json_carries_the_closed_loop(tmp_path):
    """``modes --model coupled --json`` with [control] says which controller its Floquet modes
    belong to (as ``stability`` does), and those modes decay (sigma < 0)."""
    path = tmp_path / "ctrl.toml"
    path.write_text("[control]\nenabled = true\n")
    r = run_cli("modes", "--config", path, "--model", "coupled", "--v", "14", "--mmf", "310",
                "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["control"]["enabled"] and out["control"]["kind"] == "skyhook"
    assert all(m["sigma_per_s"] < 0 for m in out["modes"])


# ------------------------------------------------------------------ done means (one point each)

def test_default_controller_damps_every_mode_rigid_and_suspended(ref_cfg):
    """Issue 26's done means at the worst speed of each vehicle on 10:30:2 m/s (measured:
    rigid 30 m/s, zeta 0.236; suspended with c_z = 0, 10 m/s, 0.068): every mode >= 5 %."""
    rigid = st.harmonic_modes(_ctrl(ref_cfg), 30.0, MMF)
    susp = st.harmonic_modes(_ctrl(ref_cfg.replace(suspension={"enabled": True, "c_z": 0.0})),
                             10.0, MMF)
    assert len(susp) == 4
    assert min(m["zeta"] for m in rigid + susp) >= 0.05
    open_ = st.harmonic_modes(ref_cfg.replace(suspension={"enabled": True, "c_z": 0.0}), 14.0,
                              MMF)
    assert min(m["zeta"] for m in open_) < 0.0     # without it a mode grows (-0.006 measured)


# ------------------------------------------------------------------ in time

@pytest.fixture(scope="module")
def runs(ref_cfg):
    from maglev_drake.studies.simulate import simulate

    args = ("coupled", 14.0, MMF, 45.0, 0.6)
    return {name: simulate(cfg, *args) for name, cfg in
            (("open", ref_cfg), ("zero", _ctrl(ref_cfg, sky_gain=0.0)),
             ("limited", _ctrl(ref_cfg, force_limit=40.0)))}


def test_zero_gain_controller_gives_the_open_loop_run(runs):
    """The zero-gain controller's force stays 0: the same steps, the same record (1e-12)."""
    a, b = runs["open"].dataset, runs["zero"].dataset
    assert_allclose(b["z"].values, a["z"].values, rtol=1e-12, atol=1e-15)
    assert_allclose(b["pitch"].values, a["pitch"].values, rtol=1e-12, atol=1e-15)
    assert b["control_force_max"].max() == 0.0


def test_saturation_is_respected_in_time(ref_cfg, runs):
    """A 40 N limit against a start 5 mm off trim (|c z_dot| reaches ~300 N): the actuator's
    integrated state reaches the limit (the command is saturated) and the applied force, what
    the record and peak_force_n report, never exceeds it; the damper absorbs on average."""
    from maglev_drake.studies import run_loop
    from maglev_drake.studies.run_settings import integrator_for

    cfg = _ctrl(ref_cfg, force_limit=40.0)
    m = run_loop.build(describe(cfg, v=14.0), MMF, 0.6)
    c0 = run_loop.state_start(m.diagram, m.diagram.GetSubsystemByName("control"))
    ran = run_loop.run(m, integrator_for(cfg, "coupled", 14.0), 0.6,
                       run_loop.start_at(m, 3, 45.0, 0.0, 14.0), lambda ctx, x, k: False)
    assert np.abs(ran.x_log[:, c0:c0 + len(cfg.vehicle.scm_x)]).max() > 0.99 * 40.0
    ds, rep = runs["limited"].dataset, runs["limited"].report["control"]
    assert ds["control_force_max"].max() <= 40.0
    assert 0.99 * 40.0 < rep["peak_force_n"] <= 40.0 and rep["force_limit_n"] == 40.0
    assert rep["mean_power_w"] < 0


# ------------------------------------------------------------------ robustness

def test_sensor_noise_moves_no_mode_and_scales_the_force_noise(ref_cfg):
    """The Kalman filter's error is independent of the motion (E = 1): tripling both sensors'
    noise leaves the closed-loop modes exactly as they were and triples the force noise
    c sqrt(P_vv) (P_vv ~ q^(3/4) r^(1/4) ~ sigma^2)."""
    from maglev_drake.studies import control_robustness as cr

    rows = {label: changes for label, changes, _ in cr.variants(ref_cfg)}
    nominal = cr.vehicles(ref_cfg)["rigid"]
    noisy = nominal.replace(**rows["sensor noise x3"])
    assert cr.worst_modes(noisy, [20.0], MMF) == cr.worst_modes(nominal, [20.0], MMF)
    ratio = ControlLaw(noisy).kalman()[2] / ControlLaw(nominal).kalman()[2]
    assert_allclose(ratio, 9.0, rtol=1e-12)


def test_lqg_designed_on_the_nominal_vehicle_keeps_its_gains(ref_cfg, monkeypatch):
    """The robustness table's LQG: inside lqg_designed_on(nominal) the nominal plant's modes are
    the redesigned ones bit for bit (the same schedule), and a perturbed plant (tau +20 %) is
    solved with the nominal gains, not a redesign: no schedule of the perturbed plant is made,
    and its modes differ from those of the controller redesigned on it."""
    from maglev_drake.studies import control_robustness as cr

    nominal = cr.vehicles(ref_cfg)["rigid"].replace(control={"kind": "lqg"})
    tau = {"ground": {"time_constant": 1.2 * ref_cfg.ground.time_constant}}
    perturbed = nominal.replace(**tau)
    redesigned = st.harmonic_modes(perturbed, 20.0, MMF)
    own = st.harmonic_modes(nominal, 20.0, MMF)
    with st.lqg_designed_on(nominal, MMF):
        assert st.harmonic_modes(nominal, 20.0, MMF) == own
        monkeypatch.setattr(st, "lqg_schedule", lambda *a: pytest.fail("redesigned"))
        kept = st.harmonic_modes(perturbed, 20.0, MMF)
    assert all(m["zeta"] > 0.05 for m in kept)
    assert max(abs(a["sigma_per_s"] - b["sigma_per_s"]) for a, b in zip(kept, redesigned)) > 1e-3


def test_levitated_touchdowns_count_contacts_between_liftoff_and_landing():
    from maglev_drake.studies.control_robustness import levitated_touchdowns

    rep = {"liftoff": {"t_s": 5.0}, "landing": {"t_s": 16.0},
           "wheels": {"contact_intervals": [[0.0, 5.0], [7.0, 7.1], [9.0, 9.2], [16.0, 20.0]]}}
    assert levitated_touchdowns(rep) == 2
    assert levitated_touchdowns({**rep, "liftoff": None}) is None


def test_report_section_renders_missing_values_as_dashes(ref_cfg):
    """The report's tables from a quick stage's shape (no time runs, no saturation run): one
    line per row and variant, a dash where a column was not computed."""
    import dataclasses

    from maglev_drake.output.report_control import section_lines

    rob = [{"variant": v, "vehicle": n, "site": "scm", "min_zeta": z, "max_sigma_per_s": -1.0,
            "at_mps": 10.0, "force_noise_rms_n": 1.4}
           for v in ("nominal", "5 ms delay") for n, z in (("rigid", 0.2), ("suspended", None))]
    rob[0]["lqg"] = {"min_zeta": 0.25, "max_sigma_per_s": -2.0, "at_mps": 12.0}
    comp = [{"row": "skyhook controller, rigid", "max_sigma_per_s": -3.6, "min_zeta": 0.236,
             "stroke_mm": None}, {"row": "LQG controller: not built"}]
    c = {"speeds_mps": [10.0, 30.0], "mmf_kat": 310.0, "robustness": rob, "saturation": None,
         "comparison": comp, "control": dataclasses.asdict(ref_cfg.control)}
    text = "\n".join(section_lines(c))
    assert "| skyhook controller, rigid | -3.600 | 23.6 % | – | – | – | – |" in text
    assert "| 5 ms delay | 20.0 % (10) | – | – | – | 1.4 |" in text
    assert "| nominal | 20.0 % (10) | – | 25.0 % (12) | – | 1.4 |" in text
    assert "Saturation" not in text


def test_animate_runs_the_controlled_vehicle(tmp_path):
    """animate drives simulate's run loop, controller included: both exit 0, the record of
    the same run carries the controller's power and the page is written."""
    import xarray as xr

    path = tmp_path / "c.toml"
    path.write_text("[control]\nenabled = true\n")
    args = ("--config", path, "--model", "coupled", "--v", "14", "--mmf", "310", "--z0-mm",
            "40", "--duration", "0.2")
    run = run_cli("simulate", *args, "--out", tmp_path / "run.nc", "--json")
    page = run_cli("animate", *args, "--out", tmp_path / "run.html")
    assert run.returncode == 0 and page.returncode == 0, page.stderr
    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as ds:
        assert float(abs(ds["control_power"]).max()) > 0.0
    assert (tmp_path / "run.html").stat().st_size > 0

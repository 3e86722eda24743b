"""Simulated sensors and the Kalman estimator in time (issue 26 item 2): the sensed points'
kinematics against the plant, the estimator's steady covariance against the closed form, the
force noise, the ideal loop as the limit of noise-free fast sampling, reproducibility."""

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from maglev_drake.config import ConfigError
from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.vehicle_model import describe

MMF = 310.0
QUIET = {"gap_noise": 1e-13, "accel_noise": 5e-11}   # the reference's ratio: the same gains


def _sensing(cfg, **keys):
    return cfg.replace(control={"enabled": True, "sensors": "simulated", **keys})


# ------------------------------------------------------------------ config

@pytest.mark.parametrize("keys, option", [({"sensors": "kalman"}, "control.sensors"),
                                          ({"seed": -3}, "control.seed"),
                                          ({"seed": 2.5}, "control.seed"),
                                          ({"gap_noise": 0.0}, "control.gap_noise"),
                                          ({"accel_noise": 0.0}, "control.accel_noise")])
def test_bad_sensor_keys_name_the_key(ref_cfg, keys, option):
    with pytest.raises(ConfigError) as e:
        _sensing(ref_cfg, **keys)
    assert option in str(e.value)


def test_simulated_sensors_are_refused_on_the_compiled_engine(ref_cfg):
    """The sampled sensors and estimators are Drake systems: the compiled route names the key
    and the way out."""
    with pytest.raises(ConfigError, match=r"control\.sensors.*--engine drake"):
        describe(_sensing(ref_cfg), "coupled", 3, v=14.0, engine="compiled").require("simulate")


def test_run_cost_counts_the_sampled_steps(ref_cfg):
    """Simulated sensors cap the step at the sample period: the estimate's time grows by
    SENSED_FACTOR, its step log at least to duration x sample_rate steps."""
    from maglev_drake.studies.run_settings import BUILD_S, SENSED_FACTOR, run_cost

    on = ref_cfg.replace(control={"enabled": True})
    b0, s0 = run_cost(on, "coupled", 20.0, 3, 14.0)
    b1, s1 = run_cost(_sensing(ref_cfg), "coupled", 20.0, 3, 14.0)
    assert_allclose(s1 - BUILD_S, SENSED_FACTOR * (s0 - BUILD_S), rtol=1e-12)
    assert b1 > b0


def test_ideal_sensors_leave_the_digest(ref_cfg):
    """The seed changes nothing with ideal sensors, so neither key enters the digest; with
    simulated sensors the seed does."""
    on = ref_cfg.replace(control={"enabled": True})
    assert on.digest() == on.replace(control={"seed": 7}).digest()
    sim = _sensing(ref_cfg)
    assert sim.digest() != sim.replace(control={"seed": 7}).digest() != on.digest()


# ------------------------------------------------------------------ the sensed points

def _check_points(pts, q0, v0, a0, truth_velocities):
    """Rates and accelerations of the sensed points against central differences of their
    heights and rates along q = q0 + v0 t + a0 t^2 / 2 (step 1e-5 s: truncation ~1e-10 of
    the values; 1e-7), the rates against an independent implementation, and the R^+ inverse
    giving back the plant state to round-off (1e-12)."""
    def state(t):
        return np.concatenate([q0 + v0 * t + 0.5 * a0 * t * t, v0 + a0 * t])

    h, hd, hdd = pts.motion(state(0.0), a0)
    dt = 1e-5
    hp, hm = pts.motion(state(dt), a0), pts.motion(state(-dt), a0)
    assert_allclose(hd, (hp[0] - hm[0]) / (2 * dt), rtol=1e-7, atol=1e-12)
    assert_allclose(hdd, (hp[1] - hm[1]) / (2 * dt), rtol=1e-7, atol=1e-10)
    assert_allclose(hd, truth_velocities(state(0.0)), rtol=1e-12, atol=1e-15)
    assert_allclose(pts.state(h, hd, state(0.0)), state(0.0), rtol=1e-12, atol=1e-15)


def test_scm_points_against_the_plant_and_their_inverse(ref_cfg):
    """The rigid body's SCMs (:func:`scm_vertical_velocities` the independent rates)."""
    from maglev_drake.dynamics.systems.sensor_system import ScmPoints
    from maglev_drake.dynamics.systems.skyhook_damper_system import scm_vertical_velocities
    from maglev_drake.dynamics.vehicle import paper_kinematics

    v = ref_cfg.vehicle
    _check_points(ScmPoints(v.scm_x), np.array([1.0, -0.05, 0.003]),
                  np.array([14.0, 0.02, -0.01]), np.array([0.1, 0.4, 0.3]),
                  lambda x: scm_vertical_velocities(paper_kinematics(x, 3), v.scm_x,
                                                    v.scm_y)[:len(v.scm_x)])


def test_bogie_points_against_the_plant_and_their_inverse(ref_cfg):
    """The suspended vehicle's bogie centres and attachment points, on the kinematics bound
    to its Drake plant (:func:`control_system.bogie_velocities` the independent rates)."""
    from maglev_drake.dynamics.systems.control_system import bogie_velocities
    from maglev_drake.dynamics.systems.sensor_system import BogiePoints
    from maglev_drake.studies import run_loop

    cfg = ref_cfg.replace(suspension={"enabled": True}, control={"enabled": True})
    kin = run_loop.build(describe(cfg, v=14.0), MMF, 0.05).diagram.GetSubsystemByName(
        "control").kin
    rng = np.random.default_rng(3)
    q0, v0, a0 = (rng.normal(0.0, s, kin.nq) for s in (0.01, 0.05, 0.5))
    v0[0], q0[0] = 14.0, 2.0
    _check_points(BogiePoints(kin), q0, v0, a0,
                  lambda x: np.concatenate(bogie_velocities(x, kin)[::-1]))


# ------------------------------------------------------------------ estimator alone

def _bench(cfg, seconds: float):
    """Sensors, estimator and the SCM controller on a body held at rest (constant plant state,
    zero acceleration): the estimator's error at every sample instant, (K, 2 m): heights then
    rates, the actuator forces (K, m) and the sensed points."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from maglev_drake.dynamics.systems.control_system import ControlSystem
    from maglev_drake.dynamics.systems.estimator_system import EstimatorSystem
    from maglev_drake.dynamics.systems.sensor_system import ScmPoints, SensorSystem
    from maglev_drake.dynamics.vehicle import paper_state

    pts, x = ScmPoints(cfg.vehicle.scm_x), paper_state(3, 0.1, 0.002, 0.0, 14.0)
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource(x))
    acc = b.AddSystem(ConstantVectorSource(np.zeros(3)))
    sen = b.AddSystem(SensorSystem(cfg, pts, 6))
    est = b.AddSystem(EstimatorSystem(cfg, pts, 6))
    b.Connect(src.get_output_port(), sen.get_input_port(0))
    b.Connect(acc.get_output_port(), sen.get_input_port(1))
    b.Connect(sen.get_output_port(), est.get_input_port(0))
    b.Connect(src.get_output_port(), est.get_input_port(1))
    ctl = b.AddSystem(ControlSystem(cfg))
    b.Connect(est.get_output_port(), ctl.get_input_port(0))
    diagram = b.Build()
    sim = Simulator(diagram)
    T = 1.0 / cfg.control.sample_rate
    sim.get_mutable_integrator().set_fixed_step_mode(True)
    sim.get_mutable_integrator().set_maximum_step_size(T)
    ectx, cctx = (s.GetMyContextFromRoot(sim.get_context()) for s in (est, ctl))
    truth = np.concatenate(pts.motion(x, np.zeros(3))[:2])
    err, force = [], []

    def log(ctx):
        err.append(ectx.get_continuous_state_vector().CopyToVector() - truth)
        force.append(cctx.get_continuous_state_vector().CopyToVector())

    sim.set_monitor(log)
    sim.Initialize()
    sim.AdvanceTo(seconds)
    return np.array(err), np.array(force), pts


def _held_covariance(law, T):
    """Oracle: the exact steady covariance at the sample instants of the filter's error
    driven by held white samples, e_{k+1} = Phi e_k + Gamma w_k (Phi = exp(A T), Gamma =
    A^-1 (Phi - I) B, w_k = (gap, acceleration) noise of variance (sigma_z^2, sigma_a^2))."""
    l1, l2, _ = law.kalman()
    A = np.array([[-l1, 1.0], [-l2, 0.0]])
    B = np.array([[l1, 0.0], [l2, 1.0]])
    Phi = scipy.linalg.expm(A * T)
    Gam = np.linalg.solve(A, (Phi - np.eye(2)) @ B)
    W = np.diag([law.r, law.q]) / T           # per-sample variances sigma^2 = density * f_s
    return scipy.linalg.solve_discrete_lyapunov(Phi, Gam @ W @ Gam.T)


def test_estimator_error_has_the_closed_form_covariance(ref_cfg):
    """At rest with the reference noises (1 kHz): the error's sample covariance over 6 s and
    the 4 SCMs' independent filters against the exact covariance of held samples (tolerance
    4 standard errors from 20 batch means, each 4-7 % measured; within 1.5 % measured), and
    that against the closed form P of control_law (deterministic: the hold's effect is of
    second order in w_o T = 0.022, 4e-5 measured; 1e-3)."""
    cfg = _sensing(ref_cfg)
    law = ControlLaw(cfg)
    err, force, pts = _bench(cfg, 6.0)
    m, start = pts.n, int(0.5 * cfg.control.sample_rate)     # 0.5 s: > 10 / w_o of start
    err, force = err[start:], force[start:]
    P = _held_covariance(law, 1.0 / cfg.control.sample_rate)
    l1, l2, pvv = law.kalman()
    closed = np.array([[np.sqrt(2) * law.q ** 0.25 * law.r ** 0.75, np.sqrt(law.q * law.r)],
                       [np.sqrt(law.q * law.r), pvv]])
    assert_allclose(P, closed, rtol=1e-3)
    for i, j in ((0, 0), (1, 1), (0, 1)):
        prod = err[:, i * m:(i + 1) * m] * err[:, j * m:(j + 1) * m]
        batches = prod[: len(prod) // 20 * 20].reshape(20, -1).mean(axis=1)
        se = batches.std(ddof=1) / np.sqrt(20)
        assert abs(prod.mean() - P[i, j]) < 4 * se, (i, j, prod.mean(), P[i, j], se)
        assert se < 0.1 * abs(P[i, j])                       # the check has teeth
    _check_force_noise(cfg, force)


def _batch_check(sq, expected, batches=20):
    """mean(sq) within 4 standard errors (batch means) of ``expected``, the error < 10 %."""
    means = sq[: len(sq) // batches * batches].reshape(batches, -1).mean(axis=1)
    se = means.std(ddof=1) / np.sqrt(batches)
    assert abs(sq.mean() - expected) < 4 * se and se < 0.1 * expected, (sq.mean(), expected, se)


def _check_force_noise(cfg, force):
    """The actuators' force noise: sum_k f_k^2 against sum_k rms_k^2 of
    :func:`estimator_noise.force_noise` (the estimator's R^+ and the actuator's lag)."""
    from maglev_drake.dynamics.estimator_noise import force_noise

    _batch_check((force ** 2).sum(axis=1), float((force_noise(cfg) ** 2).sum()))


# ------------------------------------------------------------------ in the coupled loop

def _run(cfg, step: float, duration: float, z0_mm: float = 45.0):
    """The coupled run of ``cfg`` at 14 m/s from z0 (5 mm off trim) with fixed RK5 steps
    ``step``: (run loop Model, Run)."""
    from maglev_drake.studies import run_loop

    m = run_loop.build(describe(cfg, v=14.0), MMF, duration)
    ran = run_loop.run(m, ("runge_kutta5", step, 1e-4, False), duration,
                       run_loop.start_at(m, 3, z0_mm, 0.0, 14.0), lambda ctx, x, k: False)
    return m, ran


def _gap(a, b, t, col):
    return np.abs(np.interp(t, a.t_log, a.x_log[:, col]) - np.interp(t, b.t_log, b.x_log[:, col])
                  ).max()


def _quiet_gaps(base, cols):
    """Noise-free (QUIET) sampled sensors against the ideal loop of ``base`` at f_s = 1 and 2
    kHz, fixed steps 1 / f_s, 0.2 s: the largest differences (2, len(cols)) of the step logs'
    state columns ``cols``, and the heave swing of the 2 kHz ideal run."""
    t = np.linspace(0.0, 0.2, 401)
    gaps = []
    for fs in (1000.0, 2000.0):
        ideal = base.replace(control={"enabled": True, "sample_rate": fs})
        _, a = _run(ideal, 1.0 / fs, 0.2)
        m, b = _run(_sensing(ideal, **QUIET), 1.0 / fs, 0.2)
        assert m.diagram.GetSubsystemByName("estimator") is not None
        gaps.append([_gap(a, b, t, c) for c in cols])
    return np.array(gaps), np.ptp(a.x_log[:, 1])


def test_fast_quiet_sensors_give_back_the_ideal_loop(ref_cfg):
    """Noise-free (1e-9 of the reference, the same gains) sampled sensors at f_s and 2 f_s
    against the ideal loop of the same f_s (its lag holds the hold's half sample, the
    simulated loop the real hold), the same fixed steps 1 / f_s, 0.2 s from 5 mm off trim: the
    heave and pitch differences are first order in 1 / f_s (ratios 2.03 and 2.22 measured,
    the second-order term; 1.7-2.4) and
    at 2 kHz below 0.2 % of the motion (0.12 % measured)."""
    gaps, swing = _quiet_gaps(ref_cfg, (1, 2))
    ratio = gaps[0] / gaps[1]
    assert np.all((1.7 < ratio) & (ratio < 2.4)), ratio
    assert gaps[1][0] < 2e-3 * swing


def test_same_seed_same_run_bit_for_bit(ref_cfg):
    """Two runs of one seed agree exactly (the noise is a function of seed and sample index);
    another seed's run differs."""
    cfg = _sensing(ref_cfg)
    runs = [_run(c, 0.005, 0.1)[1] for c in (cfg, cfg, cfg.replace(control={"seed": 1}))]
    assert np.array_equal(runs[0].x_log, runs[1].x_log)
    assert np.array_equal(runs[0].t_log, runs[1].t_log)
    assert not np.array_equal(runs[0].x_log, runs[2].x_log)


@pytest.mark.slow
def test_force_noise_in_a_run_at_trim(ref_cfg):
    """A 3 s coupled run from the coupled trim at 14 m/s with the reference noises, less its
    quiet twin: the actuators' force noise and the estimator's share of the command against
    the analytic values of estimator_noise (the estimator's R^+ and the actuator's lag), each
    within 4 standard errors from batch means (7-8 % measured; measured -10 % and -1 %)."""
    from maglev_drake.studies.control_robustness import measured_force_noise

    got = measured_force_noise(ref_cfg.replace(control={"enabled": True}), MMF)
    for measured, analytic, se in (("measured_rms_n", "analytic_rms_n", "standard_error_n"),
                                   ("estimator_rms_n", "estimator_analytic_n", "estimator_se_n")):
        assert abs(got[measured] - got[analytic]) < 4 * got[se], got
        assert got[se] < 0.15 * got[analytic], got


@pytest.mark.slow
def test_free_vibration_with_noise_keeps_the_modes(ref_cfg):
    """Free vibrations at 20 m/s (control_robustness.sampling_effect): the ideal loop's fit
    equals Floquet's (0.0001 in zeta measured, 0.002); the noise-free sampled loop's (the real
    hold instead of the lumped half sample) is within 0.003 in zeta and 0.5 % in f of the
    ideal's (0.0007, 0.2 % measured: the sampling moves no mode); with noise (0.03 of the
    reference's: the free motion must stay above the noise's own response, 7 um rms at the
    reference, over the 3 s fit) within 0.01 and 1 % of the noise-free fit (0.004 and 0.3 %
    measured; the fit's bias grows with the noise, -0.016 at 0.1)."""
    from maglev_drake.studies.control_robustness import QUIET, sampling_effect

    got = sampling_effect(ref_cfg.replace(control={"enabled": True}), 20.0, MMF,
                          scales=(QUIET, 0.03))

    def close(a, b, dz, rel):
        for m, n in zip(got[a]["modes"], got[b]["modes"], strict=True):
            assert abs(m["zeta"] - n["zeta"]) < dz and abs(m["f_hz"] / n["f_hz"] - 1) < rel, got

    close("ideal", "floquet", 0.002, 0.002)
    close("simulated", "ideal", 0.003, 0.005)
    close("simulated x0.03", "simulated", 0.01, 0.01)


def test_report_shows_the_noise_and_sampling_measured_in_time(ref_cfg):
    """The robustness table's force-noise cell carries the time run's value and standard
    error; the sampling line the free vibrations' worst zeta."""
    import dataclasses

    from maglev_drake.output.report_control import section_lines

    rob = [{"variant": "sensor noise x3", "vehicle": n, "site": "scm", "min_zeta": 0.2,
            "max_sigma_per_s": -1.0, "at_mps": 10.0, "force_noise_rms_n": 2.78,
            "force_noise_measured_n": 2.511, "force_noise_measured_se_n": 0.213}
           for n in ("rigid", "suspended")]
    modes = {"modes": [], "min_zeta": 0.2474}
    c = {"speeds_mps": [10.0, 30.0], "mmf_kat": 310.0, "robustness": rob, "saturation": None,
         "comparison": [], "control": dataclasses.asdict(ref_cfg.control),
         "sampling": {"v_mps": 20.0, "floquet": modes, "ideal": modes,
                      "simulated": {"modes": [], "min_zeta": 0.2481}}}
    text = "\n".join(section_lines(c))
    assert "| sensor noise x3 | 20.0 % (10) | 20.0 % (10) | – | – | 2.8; 2.51 +- 0.21 |" in text
    assert "24.74 % with the ideal loop, 24.81 % with simulated noise-free sensors" in text


@pytest.mark.slow
def test_fast_quiet_bogie_sensors_give_back_the_ideal_loop(ref_cfg):
    """The suspended vehicle with bogie actuators (c_z = 0): noise-free sampled sensors at the
    bogie centres and attachment points against the ideal loop, as the SCM test: the body's
    heave difference is first order in 1 / f_s (ratio 2.03 measured; 1.7-2.4), 6.6 um at 2 kHz
    on an 11 mm swing (below 0.2 %)."""
    gaps, swing = _quiet_gaps(ref_cfg.replace(suspension={"enabled": True, "c_z": 0.0}), (1,))
    assert 1.7 < gaps[0, 0] / gaps[1, 0] < 2.4, gaps
    assert gaps[1, 0] < 2e-3 * swing

"""The compiled floor of the coupled model (dynamics/coupled_floor.py) against the Drake run: the
same equations and the same fixed-step RK5, so the same trajectory to round-off."""

import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from maglev_drake.studies.floor import floor_batch, floor_run
from maglev_drake.studies.run_loop import StepLog, build, plant_index
from maglev_drake.studies.run_settings import integrator_for
from maglev_drake.vehicle_model import describe

V, MMF, Z0, DURATION = 14.0, 310.0, 40.0, 1.0


def drake_steps(cfg, v, mmf, z0_mm, duration):
    """(step times, body states, steps, derivative evaluations) of the Drake coupled run as
    :func:`maglev_drake.studies.simulate.simulate` integrates it (every step logged)."""
    m = build(describe(cfg, "coupled", 3, v=v), mmf, duration)
    sim = Simulator(m.diagram)
    m.initialize(sim.get_mutable_context(), 1e-3 * z0_mm, 0.0)
    scheme, h, acc, ec = integrator_for(cfg, "coupled", v)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=h,
                                         accuracy=acc, use_error_control=ec), sim)
    log = StepLog(m.diagram)
    sim.set_monitor(lambda c: (log.record(c), EventStatus.Succeeded())[1])
    sim.Initialize()
    sim.AdvanceTo(duration)
    t, x, _ = log.arrays()
    integ = sim.get_integrator()
    return (t, x[:, plant_index(m)], integ.get_num_steps_taken(),
            integ.get_num_derivative_evaluations())


@pytest.mark.slow
def test_floor_equals_the_drake_run(ref_cfg):
    """Step for step, the floor's body state equals Drake's within 1e-9 (m, rad, m/s, rad/s;
    round-off growth over 200 steps, measured ~1e-12 over 4 s; the accuracy target of the
    coupled run is 4 um / 1 urad). Drake's last step is a sliver of ~1e-13 s the floor does
    not take; six evaluations per step in both."""
    t, x, steps, evals = drake_steps(ref_cfg, V, MMF, Z0, DURATION)
    fl = floor_run(ref_cfg, V, MMF, Z0, DURATION)
    n = len(fl.t)
    assert steps - fl.steps in (0, 1) and evals == 6 * steps and fl.derivative_evaluations == \
        6 * fl.steps
    np.testing.assert_allclose(fl.t, t[:n], rtol=0, atol=1e-12)
    assert t[-1] - t[n - 1] < 1e-12
    np.testing.assert_allclose(fl.body, x[:n], rtol=0, atol=1e-9)
    assert np.ptp(fl.body[:, 1]) > 1e-4  # the body moves: a real comparison


@pytest.mark.slow
def test_floor_batch_equals_its_single_runs(ref_cfg):
    """Three cases of different speed, MMF and z(0) in one state vector: each equals its own
    floor run to 1e-12 (the vehicles do not interact; same step, the fastest case's)."""
    cases = [(13.0, 300.0, 36.0), (14.0, 310.0, 40.0), (15.0, 320.0, 44.0)]
    batch = floor_batch(ref_cfg, *np.array(cases).T, DURATION)
    assert batch.body.shape == (batch.steps + 1, 3, 6)
    for k, c in enumerate(cases):
        one = floor_run(ref_cfg, *c, DURATION)
        np.testing.assert_allclose(batch.body[:, k], one.body, rtol=0, atol=1e-12)


_NO_DRAKE = """
import sys
sys.modules["pydrake"] = None   # any import of pydrake (or a submodule) now raises ImportError
import numpy as np
from maglev_drake.config import load_config
from maglev_drake.studies.floor import floor_run
run = floor_run(load_config(), {v}, {mmf}, {z0}, {duration})
assert not [m for m in sys.modules if m.startswith("pydrake.")]
np.save(sys.argv[1], run.body[:, 1])
"""


def test_floor_runs_without_drake(ref_cfg, tmp_path):
    """``studies.floor`` imports and runs where pydrake cannot be imported, and its 0.2 s run
    gives the in-process run's z_d to 1e-12 m (the same compiled code on the same inputs: only
    round-off of a different process could differ, and it does not)."""
    case = dict(v=V, mmf=MMF, z0=Z0, duration=0.2)
    out = tmp_path / "z.npy"
    subprocess.run([sys.executable, "-c", _NO_DRAKE.format(**case), str(out)], check=True)
    z = np.load(out)
    here = floor_run(ref_cfg, V, MMF, Z0, 0.2).body[:, 1]
    assert z.shape == here.shape and len(z) > 10
    np.testing.assert_allclose(z, here, rtol=0, atol=1e-12)
    assert np.ptp(here) > 1e-6  # the body moves over 0.2 s: a real comparison

"""The state estimator in the loop: per sensed point the steady-state Kalman filter of
:mod:`maglev_drake.dynamics.control_law`, driven by the held sensor samples
(:mod:`maglev_drake.dynamics.systems.sensor_system`), and the plant state it gives any
controller.

Per sensed point, paper axes (z down), estimates (p, w) of its height and vertical velocity,
y and a the held gap and acceleration readings:

    p' = w + l1 (y - p),   w' = a + l2 (y - p),   l1 = sqrt(2) w_o, l2 = w_o^2,

w_o = (q / r)^(1/4), q = sigma_a^2 / f_s, r = sigma_z^2 / f_s (:meth:`ControlLaw.kalman`): the
continuous filter of the double integrator p'' = a whose steady covariance P has the closed
form P_vv = sqrt(2) q^(3/4) r^(1/4). A held sample sequence of variance sigma^2 per sample has
the low-frequency density sigma^2 / f_s of that model; the filter's bandwidth ~w_o (22 rad/s
at the reference noises) is far below f_s: the exact covariance of the filter on held samples
(at the sample instants) differs from the closed form at second order in w_o / f_s (4e-5 at
the reference, tested). What the error does in the loop: the controller reads R^+ of the
estimates, so its command noise is the projection of the points' independent errors, below
control_law's c sqrt(P_vv) (:func:`maglev_drake.studies.control_robustness.force_noise`).
Noise-free, the filter on held samples lags the truth by about half a sample (the velocity
error is ~a T / 2: 1 mm/s rms at 1 kHz on the coupled run's coil-passing accelerations),
which is why the controller's lumped lag leaves the hold out with simulated sensors
(:meth:`ControlLaw.lag`).

Why continuous states, not a discrete filter at the sample rate: (1) it is exactly the filter
whose closed form the loop's analysis uses, so the time run checks that analysis; (2) Drake
updates all periodic discrete events of one instant simultaneously, so a discrete filter would
read the sample of the previous tick, one sample of delay more than the zero-order hold's half
sample the analysis assumes; (3) the output depends on continuous states only, so the run
loop's record (the step log holds continuous states) reproduces the controller's input.

Start: on the true state (an initialization event sets (p, w) to the points' true heights
and rates when the Simulator initializes), so with noise-free samples at f_s -> infinity the
error e = (p - h, w - h') obeys e' = [[-l1, 1], [-l2, 0]] e, e(0) = 0: the estimate is the
truth, the ideal loop.

Output ``vehicle_state``: the plant-layout state of the estimates through the sensed points'
R^+ (:meth:`ScmPoints.state` / :meth:`BogiePoints.state`), x and x' passed through from the
plant state (the speed measurement of the line is not modelled). Its prerequisites are the
filter's state and the plant state (no feed-through from the samples). The controller takes it
on its ``vehicle_state`` input in place of the plant's; a controller's force geometry (e.g.
cos(pitch) in J^T F) then uses the estimated pitch, a relative error ~pitch x its error (< 1e-7
at trim).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem_

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw


class EstimatorSystem(LeafSystem_[float]):
    """The Kalman filters of the sensed points and their plant state (module docstring).

    Inputs ``samples`` (the sensor system's 2 m held readings) and ``plant_state``; output
    ``vehicle_state`` (the plant's layout); continuous state (p_1..p_m, w_1..w_m), paper axes.

    Parameters
    ----------
    cfg : Config
        ``[control]`` (its noises and sample rate set the gains).
    points : ScmPoints or BogiePoints
        The sensed points (:mod:`~maglev_drake.dynamics.systems.sensor_system`).
    n_state : int
        Size of the plant's state.
    """

    def __init__(self, cfg: Config, points, n_state: int):
        super().__init__()
        m = points.n
        self.points, self.m = points, m
        self.l1, self.l2, _ = ControlLaw(cfg).kalman()
        self.DeclareContinuousState(2 * m)
        self.DeclareVectorInputPort("samples", 2 * m)
        plant = self.DeclareVectorInputPort("plant_state", n_state)
        self.DeclareVectorOutputPort(
            "vehicle_state", n_state, self._estimate,
            prerequisites_of_calc={self.xc_ticket(), self.input_port_ticket(plant.get_index())})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._start)

    def _estimate(self, context, out):
        x = context.get_continuous_state_vector().CopyToVector()
        out.SetFromVector(self.points.state(x[:self.m], x[self.m:],
                                            self.get_input_port(1).Eval(context)))

    def _start(self, context, state):
        plant = self.get_input_port(1).Eval(context)
        h, hd, _ = self.points.motion(plant, np.zeros(len(plant) // 2))
        state.get_mutable_continuous_state().SetFromVector(np.concatenate([h, hd]))

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        u = self.get_input_port(0).Eval(context)
        p, w = x[:self.m], x[self.m:]
        innovation = u[:self.m] - p
        derivatives.get_mutable_vector().SetFromVector(
            np.concatenate([w + self.l1 * innovation, u[self.m:] + self.l2 * innovation]))

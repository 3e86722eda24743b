"""The diagrams of the suspended vehicle (coupled and mean-force): the plant of
:mod:`maglev_drake.dynamics.suspended_plant` (car body on bogies, its SCM kinematics) wired to the
coupled coil-current system as :func:`maglev_drake.dynamics.builders.build_coupled_diagram`
wires the rigid body (plant state -> coil system -> generalized force of the SCM forces on the
bogies). The physics, axes (paper z down, Drake z up: ``dynamics/frames.py``) and assumptions
are the plant module's; this module only wires.
"""

from __future__ import annotations

from pydrake.systems.primitives import ConstantVectorSource

from maglev_drake.config import Config
from maglev_drake.dynamics.builders import CoupledHandles, MeanForceHandles, _vehicle_with_force
from maglev_drake.dynamics.suspended_plant import SuspendedKinematics, add_suspended_vehicle
from maglev_drake.dynamics.systems.coil_current_system import CoilCurrentSystem
from maglev_drake.dynamics.systems.mean_force_system import SuspendedMeanForceSystem


def _plant_adder(kin: SuspendedKinematics):
    """``add_plant`` of ``_vehicle_with_force``: the suspended plant, ``kin`` bound to it."""
    def add_plant(builder, cfg_, dof_):
        plant, handles = add_suspended_vehicle(builder, cfg_)
        kin.bind(handles)
        return plant, handles

    return add_plant


def build_suspended_coupled_diagram(cfg: Config, v: float, mmf_kat: float, dof: int = 3,
                                    motional=None, damping: float = 0.0, n_coils=None):
    """The coupled diagram of :func:`maglev_drake.dynamics.builders.build_coupled_diagram`
    with the suspended plant; return ``(diagram, CoupledHandles)`` (``vehicle``: the
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedHandles`). 3-DOF body, no skyhook
    dampers."""
    if dof != 3 or damping:
        raise ValueError("the suspended coupled diagram is 3-DOF without skyhook dampers")
    kin = SuspendedKinematics(cfg)
    coils = CoilCurrentSystem(cfg, mmf_kat, 3, motional, n_coils=n_coils, kinematics=kin)
    source = ConstantVectorSource(coils.model.scm_inputs)
    source.set_name("scm_currents")
    diagram, plant, vehicle = _vehicle_with_force(
        cfg, 3, coils, "coil_currents",
        ["scm_forces", "drag", "joule_power", "magnetic_energy", "scm_power"],
        diagram_name="coupled_suspended", inputs={"scm_currents": source},
        add_plant=_plant_adder(kin))
    return diagram, CoupledHandles(dof=3, v=float(v), plant=plant, vehicle=vehicle, coils=coils,
                                   damper=None, scm_source=source)


def build_suspended_mean_diagram(cfg: Config, curves):
    """The suspended plant with the mean-force springs on its bogies
    (:class:`~maglev_drake.dynamics.systems.mean_force_system.SuspendedMeanForceSystem`);
    return ``(diagram, MeanForceHandles)`` (``vehicle``: the
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedHandles`, ``force.kin`` the bound
    kinematics). 3-DOF body."""
    kin = SuspendedKinematics(cfg)
    force = SuspendedMeanForceSystem(kin, curves)
    diagram, plant, vehicle = _vehicle_with_force(cfg, 3, force, "mean_force", ["scm_forces"],
                                                  diagram_name="mean_suspended",
                                                  add_plant=_plant_adder(kin))
    return diagram, MeanForceHandles(dof=3, plant=plant, vehicle=vehicle, force=force)

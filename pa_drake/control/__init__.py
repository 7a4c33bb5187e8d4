"""Controller of paper §2.5: the energy tank and the tank-based Cartesian impedance."""

from pa_drake.control.impedance import TankImpedanceController
from pa_drake.control.tank import TankConstants, fall, rise, tank_constants, tank_step_work

__all__ = [
    "TankConstants",
    "TankImpedanceController",
    "fall",
    "rise",
    "tank_constants",
    "tank_step_work",
]

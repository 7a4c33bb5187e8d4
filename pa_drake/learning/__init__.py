"""The three learning blocks of the method (paper §2.2–2.4), each a discrete-time Drake LeafSystem.

* :class:`AdaptiveFrequencyOscillators` — frequencies ω_i and common frequency Ω, eqs. (1), (5)–(10)
* :class:`PeriodicDmp` — phase Φ and desired trajectory p_d learned online by RLS, eqs. (11)–(18)
* :class:`RoleAllocation` — automation level κ and stiffness K_v, eqs. (2)–(4)

Each module holds a numerically plain core (functions on floats/arrays, usable without Drake) and
a thin LeafSystem around it whose whole state lives in the Context's discrete state.
"""

from pa_drake.learning.dmp import PeriodicDmp
from pa_drake.learning.oscillators import AdaptiveFrequencyOscillators
from pa_drake.learning.role_allocation import RoleAllocation

__all__ = ["AdaptiveFrequencyOscillators", "PeriodicDmp", "RoleAllocation"]

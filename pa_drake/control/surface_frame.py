"""The task frame of a surface whose normal the robot estimates, and the in-plane coordinates.

With the surface's outward unit normal n (the estimate of :mod:`pa_drake.robot.surface_normal`,
or the known normal), the task frame is the world frame turned by the smallest rotation that
takes the guessed normal axis e_a (``task.force_controlled_axis``) onto n (Rodrigues)::

    (F1)  R(n) = I + [w]× + [w]×² / (1 + c),    w = e_a × n,    c = e_a · n     (c > −1)

Its column a is n; the other two columns span the surface's plane and are the world axes they
replace (x and y for a z guess), turned with it. A level table with n = e_a gives R = I exactly:
the task frame is then the world frame and the paper's axis-aligned law is unchanged.

The learners (oscillators, DMP, role allocation) work on the m ≤ 2 learned in-plane coordinates
y, the columns B = R(n)[:, learned] of the frame, about an anchor c (the home tool position)::

    (F2)  y = Bᵀ (p − c),    ẏ = Bᵀ ṗ,    F_h,plane = Bᵀ F_h
    (F3)  p_d = c + B y_d,   ṗ_d = B ẏ_d,   p̈_d = B ÿ_d

The anchor is where the work is: when B turns by δ, y of a point at distance r from c moves by
≈ r δ, so near the pattern (r ≈ its size) a small turn of the estimate moves the coordinates
little. The component of p_d along n is c's: the impedance has no stiffness along n, so it does
not act.

Ports of :class:`SurfaceCoordinates` (world frame, m the number of learned axes; outputs are
computed from the inputs, which are all state outputs upstream, so no algebraic loop):

================================ ==== ===========================================================
input  ``normal``                  3   n, the surface's outward unit normal [-]
input  ``tool_position``           3   p [m]
input  ``tool_velocity``           3   ṗ [m/s]
input  ``external_force``          3   F_h [N]
input  ``desired_position``        m   y_d [m]
input  ``desired_velocity``        m   ẏ_d [m/s]
input  ``desired_acceleration``    m   ÿ_d [m/s²]
output ``position``                m   y of (F2) [m]
output ``velocity``                m   ẏ of (F2) [m/s]
output ``in_plane_force``          m   Bᵀ F_h of (F2) [N]
output ``world_position``          3   p_d of (F3) [m]
output ``world_velocity``          3   ṗ_d of (F3) [m/s]
output ``world_acceleration``      3   p̈_d of (F3) [m/s²]
output ``basis``                  3m   B of (F2), row by row [-]
================================ ==== ===========================================================
"""

import math

import numpy as np
import numpy.typing as npt
from pydrake.systems.framework import LeafSystem

__all__ = ["SurfaceCoordinates", "surface_rotation"]

#: Below this 1 + c the normal points (almost) opposite the guessed axis: (F1) is undefined.
_OPPOSITE = 1e-6


def surface_rotation(axis: int, normal: npt.ArrayLike) -> np.ndarray:
    """(F1): the smallest rotation R (3×3) that takes the world axis ``axis`` (0, 1, 2) onto the
    unit vector ``normal``; R[:, axis] = normal. Raises ValueError when ``normal`` is not finite
    and non-zero, or points opposite the axis."""
    nx, ny, nz = (float(c) for c in np.asarray(normal, dtype=float).reshape(3))
    size = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not (math.isfinite(size) and size > 1e-9):
        raise ValueError(f"normal = {normal!r} is invalid: must be a finite non-zero 3-vector")
    n = (nx / size, ny / size, nz / size)
    c = n[axis]
    if 1.0 + c < _OPPOSITE:
        raise ValueError(f"normal = {normal!r} points opposite the guessed axis {axis}")
    # w = e_a × n; R = I + [w]× + [w]×² / (1 + c), [w]×² = w wᵀ − |w|² I.
    j, k = (axis + 1) % 3, (axis + 2) % 3
    w = [0.0, 0.0, 0.0]
    w[k] = n[j]
    w[j] = -n[k]
    h = 1.0 / (1.0 + c)
    w2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    R = np.empty((3, 3))
    for r in range(3):
        for q in range(3):
            R[r, q] = (1.0 if r == q else 0.0) + h * (w[r] * w[q] - (w2 if r == q else 0.0))
    R[0, 1] -= w[2]
    R[0, 2] += w[1]
    R[1, 0] += w[2]
    R[1, 2] -= w[0]
    R[2, 0] -= w[1]
    R[2, 1] += w[0]
    return R


class SurfaceCoordinates(LeafSystem):
    """The learned in-plane coordinates of a surface of normal n, (F1)–(F3) of the module
    docstring (which lists the ports)."""

    def __init__(self, normal_axis: int, learned_axes: list[int], anchor: npt.ArrayLike) -> None:
        """
        Args:
            normal_axis: the world axis the frame turns onto n (the force-controlled axis).
            learned_axes: the world axes whose turned images are the learned directions.
            anchor: c of (F2)–(F3), world [m].
        """
        super().__init__()
        if normal_axis in learned_axes or not learned_axes or len(learned_axes) > 2:
            raise ValueError(
                f"learned_axes = {learned_axes!r} is invalid: 1 or 2 axes, not the normal "
                f"axis {normal_axis}"
            )
        self._axis = int(normal_axis)
        self._learned = list(learned_axes)
        self._c = np.asarray(anchor, dtype=float).reshape(3).copy()
        m = len(self._learned)
        self._u_n = self.DeclareVectorInputPort("normal", 3)
        self._u_p = self.DeclareVectorInputPort("tool_position", 3)
        self._u_v = self.DeclareVectorInputPort("tool_velocity", 3)
        self._u_f = self.DeclareVectorInputPort("external_force", 3)
        self._u_yd = self.DeclareVectorInputPort("desired_position", m)
        self._u_vd = self.DeclareVectorInputPort("desired_velocity", m)
        self._u_ad = self.DeclareVectorInputPort("desired_acceleration", m)
        self._basis_port = self.DeclareVectorOutputPort(
            "basis", 3 * m, self._calc_basis, prerequisites_of_calc={self._u_n.ticket()}
        )
        n_t = {self._basis_port.cache_entry().ticket()}  # type: ignore[attr-defined]
        self.DeclareVectorOutputPort(
            "position", m, self._calc_y, prerequisites_of_calc=n_t | {self._u_p.ticket()}
        )
        self.DeclareVectorOutputPort(
            "velocity", m, self._calc_v, prerequisites_of_calc=n_t | {self._u_v.ticket()}
        )
        self.DeclareVectorOutputPort(
            "in_plane_force", m, self._calc_f, prerequisites_of_calc=n_t | {self._u_f.ticket()}
        )
        self.DeclareVectorOutputPort(
            "world_position", 3, self._calc_pd, prerequisites_of_calc=n_t | {self._u_yd.ticket()}
        )
        self.DeclareVectorOutputPort(
            "world_velocity", 3, self._calc_vd, prerequisites_of_calc=n_t | {self._u_vd.ticket()}
        )
        self.DeclareVectorOutputPort(
            "world_acceleration",
            3,
            self._calc_ad,
            prerequisites_of_calc=n_t | {self._u_ad.ticket()},
        )

    def basis(self, normal: npt.ArrayLike) -> np.ndarray:
        """B = R(n)[:, learned] of (F2) (3×m)."""
        return surface_rotation(self._axis, normal)[:, self._learned]

    def _calc_basis(self, context, out) -> None:
        out.SetFromVector(self.basis(np.asarray(self._u_n.Eval(context))).ravel())

    def _b(self, context) -> np.ndarray:
        return np.asarray(self._basis_port.Eval(context)).reshape(3, -1)

    def _calc_y(self, context, out) -> None:
        out.SetFromVector(self._b(context).T @ (self._u_p.Eval(context) - self._c))

    def _calc_v(self, context, out) -> None:
        out.SetFromVector(self._b(context).T @ self._u_v.Eval(context))

    def _calc_f(self, context, out) -> None:
        out.SetFromVector(self._b(context).T @ self._u_f.Eval(context))

    def _calc_pd(self, context, out) -> None:
        out.SetFromVector(self._c + self._b(context) @ self._u_yd.Eval(context))

    def _calc_vd(self, context, out) -> None:
        out.SetFromVector(self._b(context) @ self._u_vd.Eval(context))

    def _calc_ad(self, context, out) -> None:
        out.SetFromVector(self._b(context) @ self._u_ad.Eval(context))

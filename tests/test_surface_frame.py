"""The task frame of a surface (F1) and its in-plane coordinates (F2)–(F3), against geometry:
a rotation that takes the guessed axis onto n by the smallest angle, and points of a known plane."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from pa_drake.control.surface_frame import SurfaceCoordinates, surface_rotation


def _unit(rng, axis):
    while True:
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        if n[axis] > -0.9:
            return n


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("seed", range(5))
def test_the_frame_is_the_smallest_rotation_onto_the_normal(axis, seed):
    n = _unit(np.random.default_rng(seed), axis)
    R = surface_rotation(axis, 3.0 * n)  # any length
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R[:, axis], n, atol=1e-12)
    # The smallest rotation: its angle is the angle between e_a and n, about e_a × n.
    e = np.eye(3)[axis]
    angle = math.acos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    assert angle == pytest.approx(math.acos(np.clip(e @ n, -1.0, 1.0)), abs=1e-9)
    w = np.cross(e, n)
    if np.linalg.norm(w) > 1e-6:
        np.testing.assert_allclose(R @ w, w, atol=1e-12)


def test_a_level_normal_is_the_identity_exactly():
    for axis in range(3):
        assert np.array_equal(surface_rotation(axis, np.eye(3)[axis]), np.eye(3))


def test_a_20_degree_tilt_about_x_turns_y_and_z():
    c, s = math.cos(math.radians(20)), math.sin(math.radians(20))
    R = surface_rotation(2, [0.0, -s, c])
    np.testing.assert_allclose(R, [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-12)


@pytest.mark.parametrize("normal", [[0, 0, -1], [0, 0, 0], [np.nan, 0, 1]])
def test_an_opposite_or_invalid_normal_is_refused(normal):
    with pytest.raises(ValueError, match="normal"):
        surface_rotation(2, normal)


def _coordinates(normal, p, v, f, y_d, anchor):
    builder = DiagramBuilder()
    coords = builder.AddSystem(SurfaceCoordinates(2, [0, 1], anchor))
    values = dict(
        normal=normal,
        tool_position=p,
        tool_velocity=v,
        external_force=f,
        desired_position=y_d,
        desired_velocity=y_d,
        desired_acceleration=y_d,
    )
    for name, value in values.items():
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float)))
        builder.Connect(src.get_output_port(), coords.GetInputPort(name))
    diagram = builder.Build()
    ctx = coords.GetMyContextFromRoot(diagram.CreateDefaultContext())
    return {
        name: coords.GetOutputPort(name).Eval(ctx)
        for name in (
            "position",
            "velocity",
            "in_plane_force",
            "world_position",
            "world_velocity",
            "world_acceleration",
        )
    }


def test_points_of_a_tilted_plane_keep_their_distances_and_round_trip():
    rng = np.random.default_rng(3)
    n = _unit(rng, 2)
    n = n if n[2] > 0.5 else np.array([0.2, -0.3, 0.93]) / np.linalg.norm([0.2, -0.3, 0.93])
    c = np.array([0.55, 0.0, 0.2])
    R = surface_rotation(2, n)
    y = np.array([0.04, -0.02])
    # A point of the plane through c, and one 5 mm off it along n: the same coordinates.
    p = c + R[:, :2] @ y
    out = _coordinates(n, p + 0.005 * n, 0.3 * n + R[:, :2] @ [0.1, 0.2], 7.0 * n, y, c)
    np.testing.assert_allclose(out["position"], y, atol=1e-12)
    np.testing.assert_allclose(out["velocity"], [0.1, 0.2], atol=1e-12)
    np.testing.assert_allclose(out["in_plane_force"], [0.0, 0.0], atol=1e-12)  # F_h along n
    np.testing.assert_allclose(out["world_position"], p, atol=1e-12)
    np.testing.assert_allclose(out["world_velocity"], R[:, :2] @ y, atol=1e-12)
    assert float(np.asarray(out["world_acceleration"]) @ n) == pytest.approx(0.0, abs=1e-12)

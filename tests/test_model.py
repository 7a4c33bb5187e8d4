"""The LWR4+ model and its world against the fact sheet, and the sponge against physics."""

import itertools

import numpy as np
import pytest
from pydrake.geometry import HalfSpace
from pydrake.systems.framework import DiagramBuilder

from pa_drake.robot import (
    HOME_FLANGE_POSITION,
    HOME_Q,
    JOINT_NAMES,
    LINK_NAMES,
    TOOL_LENGTH,
    add_arm_world,
    home_tool_pose,
    set_home_pose,
)

# Fact sheet: position ± deg, speed deg/s, torque N·m.
SHEET_LIMITS = [
    (170, 110, 176),
    (120, 110, 176),
    (170, 128, 100),
    (120, 128, 100),
    (170, 204, 100),
    (120, 184, 38),
    (170, 184, 38),
]


@pytest.fixture(scope="module")
def world():
    return add_arm_world(DiagramBuilder(), table_height=0.19)


def test_parses_with_seven_actuated_joints_and_sheet_limits(world):
    plant = world.plant
    assert plant.is_finalized()
    assert plant.time_step() == pytest.approx(1e-3)
    assert plant.num_positions() == plant.num_velocities() == plant.num_actuators() == 7
    assert plant.num_actuated_dofs(world.arm) == 7
    for name, (pos, speed, torque) in zip(JOINT_NAMES, SHEET_LIMITS, strict=False):
        joint = plant.GetJointByName(name, world.arm)
        assert joint.position_lower_limits()[0] == pytest.approx(-np.radians(pos), abs=1e-6)
        assert joint.position_upper_limits()[0] == pytest.approx(np.radians(pos), abs=1e-6)
        assert joint.velocity_upper_limits()[0] == pytest.approx(np.radians(speed), abs=1e-6)
        assert joint.default_damping() == pytest.approx(0.15)
        actuator = plant.get_joint_actuator(
            next(
                i
                for i in plant.GetJointActuatorIndices(world.arm)
                if plant.get_joint_actuator(i).joint().name() == name
            )
        )
        assert actuator.effort_limit() == pytest.approx(torque)
    np.testing.assert_allclose(world.torque_limits, [t for _, _, t in SHEET_LIMITS])


def test_mass_is_the_spec_mass(world):
    plant = world.plant
    links = [plant.GetBodyByName(n, world.arm) for n in LINK_NAMES]
    total = sum(b.default_mass() for b in links)
    moving = sum(b.default_mass() for b in links[1:])
    # KUKA: "approx. 16 kg"; the CAD values (13.6 kg) with links 1-7 scaled by 1.1913.
    assert total == pytest.approx(16.0, abs=0.01)
    assert moving == pytest.approx(12.415 * 1.1913, abs=0.01)
    assert links[0].default_mass() == pytest.approx(1.21)
    tool = sum(plant.get_body(i).default_mass() for i in plant.GetBodyIndices(world.tool))
    assert tool == pytest.approx(0.38)
    # Spatial inertias are physically valid (Drake checks the triangle inequalities).
    for body in links[1:]:
        assert body.default_spatial_inertia().IsPhysicallyValid()


def test_home_pose_flange_matches_sheet_forward_kinematics(world):
    plant = world.plant
    context = plant.CreateDefaultContext()
    set_home_pose(world, context)
    X_WF = world.flange_frame.CalcPoseInWorld(context)
    np.testing.assert_allclose(X_WF.translation(), HOME_FLANGE_POSITION, atol=1e-3)
    # ...pointing straight down, and the tool tip 0.10 m further along the flange axis.
    assert X_WF.rotation().matrix()[:, 2] @ [0, 0, -1] > 1 - 1e-9
    tip = home_tool_pose(world).translation()
    np.testing.assert_allclose(tip, X_WF.translation() + np.array([0, 0, -TOOL_LENGTH]), atol=1e-9)


def test_chain_matches_sheet_dh_parameters(world):
    """The URDF chain against the sheet's standard DH table (all a_i = 0), anywhere."""
    d = [0.3105, 0, 0.40, 0, 0.39, 0, 0.078]
    alpha = np.radians([90, -90, -90, 90, 90, -90, 0])

    def flange_dh(q):
        T = np.eye(4)
        for qi, di, ai in zip(q, d, alpha, strict=False):
            ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(ai), np.sin(ai)
            T = T @ np.array(
                [
                    [ct, -st * ca, st * sa, 0],
                    [st, ct * ca, -ct * sa, 0],
                    [0, sa, ca, di],
                    [0, 0, 0, 1],
                ]
            )
        return T[:3, 3]

    plant = world.plant
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    for q in [HOME_Q, *rng.uniform(-2.0, 2.0, (10, 7))]:
        plant.SetPositions(context, q)
        np.testing.assert_allclose(
            world.flange_frame.CalcPoseInWorld(context).translation(), flange_dh(q), atol=1e-9
        )


def test_collision_filters(world):
    plant, inspector = world.plant, world.scene_graph.model_inspector()

    def geometries(name, instance=None):
        body = plant.GetBodyByName(name, instance or world.arm)
        return plant.GetCollisionGeometriesForBody(body)

    def filtered(a, b):
        return all(inspector.CollisionFiltered(g, h) for g in a for h in b)

    for a, b in itertools.pairwise(LINK_NAMES):
        assert filtered(geometries(a), geometries(b)), (a, b)
    tool = geometries("tool_body", world.tool)
    for a in ("link_5", "link_6", "link_7"):
        for b in ("link_5", "link_6", "link_7"):
            if a != b:
                assert filtered(geometries(a), geometries(b))
        assert filtered(geometries(a), tool)
    # Non-adjacent links away from the wrist still collide, and so do the tool and the table.
    assert not filtered(geometries("link_2"), geometries("link_6"))
    assert not filtered(tool, [world.table_geometry])
    assert not filtered(geometries("link_4"), [world.table_geometry])
    assert filtered(geometries("link_1"), [world.table_geometry])
    assert isinstance(inspector.GetShape(world.table_geometry), HalfSpace)


def test_sponge_is_compliant_hydroelastic(world):
    inspector = world.scene_graph.model_inspector()
    props = inspector.GetProximityProperties(world.sponge_geometry)
    assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == pytest.approx(5e3)
    assert props.GetProperty("material", "relaxation_time") == pytest.approx(0.05)
    friction = props.GetProperty("material", "coulomb_friction")
    assert friction.dynamic_friction() == pytest.approx(0.3)
    table = inspector.GetProximityProperties(world.table_geometry)
    assert table.GetProperty("material", "relaxation_time") == 0.0
    assert table.GetProperty("material", "coulomb_friction").dynamic_friction() == pytest.approx(
        0.3
    )


def test_sponge_presses_on_table_with_ten_newtons(loop_factory):
    """Z force-controlled (K^Z = 0, F_f^Z = 10 N): the table carries 10 N through the sponge
    over its whole face, and the sponge compresses by a few millimetres (5.9 mm simulated)."""
    table = 0.19
    loop = loop_factory(
        table_height=table, stiffness=(2500.0, 2500.0, 0.0), force_feedforward=(0.0, 0.0, 10.0)
    )
    loop.run(1.5)
    plant = loop.world.plant
    context = loop.plant_context()
    results = plant.get_contact_results_output_port().Eval(context)
    assert results.num_hydroelastic_contacts() == 1
    force = results.hydroelastic_contact_info(0).F_Ac_W().translational()
    normal = abs(force[2])
    assert normal == pytest.approx(10.0, rel=0.02)
    assert results.hydroelastic_contact_info(0).contact_surface().total_area() == pytest.approx(
        0.08 * 0.08, rel=0.05
    )
    tip = loop.world.tool_frame.CalcPoseInWorld(context).translation()
    compression = table - tip[2]
    assert 0.003 < compression < 0.007
    # At rest any tangential force is static friction (a pre-load from landing), within μN.
    assert np.hypot(force[0], force[1]) < 0.3 * normal

"""The LWR4+ arm with its wiping tool (and optionally a table) in a Drake MultibodyPlant.

:func:`add_arm_world` is the one builder of the robot's world, shared by tests, simulations and
benchmarks. It adds to a ``DiagramBuilder``

* a discrete ``MultibodyPlant`` (SAP contact solver, 1 ms by default, hydroelastic contact with
  point-contact fallback) and its ``SceneGraph``;
* the arm of ``models/lwr4plus.urdf`` welded to the world at its mounting face;
* the tool of ``models/sponge_tool.sdf`` welded to the flange (``link_7``): a handle the operator
  grasps and a compliant hydroelastic sponge whose contact face carries the ``tool_tip`` frame;
* optionally a table: a rigid hydroelastic ``HalfSpace`` for contact (much cheaper than a box in
  the contact query) with a box for the visual; welded to the world, or (``movable_table``) on a
  prismatic joint along its normal, held by a stiff PD-controlled actuator, so that a scenario can
  move the surface at run time (a surface fault);

and returns an :class:`ArmWorld` that names the parts the rest of the project uses.

Actuation is the arm's joint torque (7-vector); its effort limits are the joint torque limits of the
fact sheet, and the controller saturates its command to the same limits.
"""

import dataclasses
import importlib.resources
import itertools
import math
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    GeometryId,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    Frame,
    ModelInstanceIndex,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    RigidBody,
    SpatialInertia,
)
from pydrake.systems.framework import Context, DiagramBuilder, InputPort, OutputPort

#: Folder of the project's robot models: the package ``pa_drake.models`` (the repository's
#: ``models/`` folder, installed as package data).
MODELS_DIR = Path(str(importlib.resources.files("pa_drake.models")))
#: KUKA LWR4+ authored from the fact sheet.
ARM_URDF = MODELS_DIR / "lwr4plus.urdf"
#: Sponge wiping tool with handle, welded to the flange.
TOOL_SDF = MODELS_DIR / "sponge_tool.sdf"

#: Number of arm joints (all actuated).
NUM_JOINTS = 7
#: Joint names A1..A7 in the URDF.
JOINT_NAMES = tuple(f"joint_{i}" for i in range(1, NUM_JOINTS + 1))
#: Link names, base first.
LINK_NAMES = tuple(f"link_{i}" for i in range(NUM_JOINTS + 1))

#: Home pose for wiping, [0, -38, 0, 91, 0, -51, 0] deg: flange at (0.549, 0, 0.302) m pointing
#: straight down, smallest joint-limit margin 29 deg.
HOME_Q = np.radians([0.0, -38.0, 0.0, 91.0, 0.0, -51.0, 0.0])
#: Flange (link_7 origin) position at HOME_Q from the fact sheet's forward kinematics, m.
HOME_FLANGE_POSITION = np.array([0.549, 0.0, 0.302])
#: Distance from the flange face to the sponge's contact face (tool_tip) along the tool axis, m.
TOOL_LENGTH = 0.10

#: Joint torque limits A1..A7, N·m (fact sheet).
TORQUE_LIMITS = np.array([176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0])
#: Joint position limits (symmetric), rad.
POSITION_LIMITS = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0])
#: Joint speed limits, rad/s.
VELOCITY_LIMITS = np.radians([110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0])

#: Table surface friction: the same as the sponge's, so the pair's combined coefficient is 0.3.
TABLE_FRICTION = CoulombFriction(static_friction=0.35, dynamic_friction=0.3)
#: Default size of the table's box visual (x, y, thickness), m.
TABLE_VISUAL_SIZE = (0.6, 0.8, 0.04)
#: Default centre of the table top in x, y (in front of the arm, under the home pose's tool).
TABLE_VISUAL_CENTER_XY = (0.55, 0.0)
#: Movable table: mass of its body (kg) and the gains of the PD actuator that holds it on its
#: prismatic joint (SAP applies the PD implicitly, stable at any gain): ω = √(kp/m) ≈ 450 rad/s,
#: critically damped; the sponge's 10 N and the table's weight sag it by 0.06 mm.
MOVABLE_TABLE_MASS = 5.0
MOVABLE_TABLE_GAINS = (1.0e6, 4472.0)
#: Tilting table: mass of the cradle between its two hinges (kg) and the gains of the PD
#: actuators that hold the hinges (N·m/rad, N·m·s/rad): with the table's inertia about x
#: (0.27 kg·m²) ω ≈ 610 rad/s, critically damped; the sponge's 10 N at 0.1 m from the hinge
#: turns it by 1e-5 rad.
TILTING_TABLE_CRADLE_MASS = 1.0
TILTING_TABLE_GAINS = (1.0e5, 330.0)


@dataclasses.dataclass(frozen=True)
class ArmWorld:
    """The parts of the robot's world that controllers, sims and tests use.

    Attributes:
        plant: the finalized discrete MultibodyPlant.
        scene_graph: its SceneGraph.
        arm: model instance of the LWR4+ (7 positions, 7 velocities, 7 actuators).
        tool: model instance of the sponge tool (welded, no degrees of freedom).
        tool_frame: the ``tool_tip`` frame at the centre of the sponge's contact face: the
            end-effector point the impedance controller regulates.
        flange_frame: ``link_7``'s frame, at the centre of the flange face.
        handle_body: the body carrying the handle (the tool body).
        handle_point: position of the handle's grasp point in ``handle_body``'s frame, m; the
            point at which a simulated operator force is applied
            (``ExternallyAppliedSpatialForce.p_BoBq_B``).
        torque_limits: joint torque limits A1..A7, N·m (also the actuators' effort limits).
        position_lower, position_upper: joint position limits, rad.
        velocity_limits: joint speed limits, rad/s (reported, not enforced by the plant).
        time_step: the plant's discrete period, s.
        table_height: z of the table top in world, m, or None without a table.
        table_geometry: the table's collision geometry (a half-space), or None.
        table_normal: the table's outward unit normal in world (3), or None without a table.
        table_instance: model instance of a movable table (one prismatic joint along the
            normal, q = 0 at ``table_height``; its desired state [q_d, v_d] goes to
            ``plant.get_desired_state_input_port(table_instance)``), or None.
        sponge_geometry: the sponge's compliant hydroelastic collision geometry.
    """

    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: ModelInstanceIndex
    tool: ModelInstanceIndex
    tool_frame: Frame
    flange_frame: Frame
    handle_body: RigidBody
    handle_point: np.ndarray
    torque_limits: np.ndarray
    position_lower: np.ndarray
    position_upper: np.ndarray
    velocity_limits: np.ndarray
    time_step: float
    table_height: float | None
    table_geometry: GeometryId | None
    sponge_geometry: GeometryId
    table_normal: np.ndarray | None = None
    table_instance: ModelInstanceIndex | None = None

    @property
    def num_joints(self) -> int:
        return NUM_JOINTS

    @property
    def contact_radius(self) -> float:
        """The largest distance from the tool tip to a point of the sponge's contact face (the
        half-diagonal of its box's face), m."""
        box = self.scene_graph.model_inspector().GetShape(self.sponge_geometry)
        return 0.5 * math.hypot(box.width(), box.depth())

    def state_output_port(self) -> OutputPort:
        """The arm's state output (14: q, v), the controller's ``robot_state``."""
        return self.plant.get_state_output_port(self.arm)

    def actuation_input_port(self) -> InputPort:
        """The arm's joint torque input (7-vector)."""
        return self.plant.get_actuation_input_port(self.arm)


def add_arm_world(
    builder: DiagramBuilder,
    time_step: float = 1e-3,
    table_height: float | None = None,
    *,
    table_visual_size: tuple[float, float, float] = TABLE_VISUAL_SIZE,
    table_visual_center_xy: tuple[float, float] = TABLE_VISUAL_CENTER_XY,
    contact_model: str = "hydroelastic_with_fallback",
    table_normal: tuple[float, float, float] = (0.0, 0.0, 1.0),
    movable_table: bool = False,
    tilting_table: bool = False,
) -> ArmWorld:
    """Add the arm, its tool and optionally a table to ``builder``; return the finalized world.

    Args:
        builder: a ``pydrake.systems.framework.DiagramBuilder``.
        time_step: the plant's discrete period, s (> 0; SAP needs a discrete plant).
        table_height: z of the table top in world, m. None adds no table. At HOME_Q the tool
            tip is at z = 0.302 - 0.10 = 0.202 m, 0.549 m in front of the base; a table at, e.g.,
            0.19 m is touched by moving the tip down 12 mm. The table's contact geometry is a
            half-space: it collides with the tool and links 2-7 only (the base and link 1 stand
            beside its edge, at heights the half-space would otherwise cover).
        table_visual_size: (x, y, thickness) of the table's box visual, m.
        table_visual_center_xy: centre of the box visual's top in x, y, m.
        contact_model: MultibodyPlantConfig.contact_model.
        table_normal: the table's outward normal (normalised here); the surface passes through
            (table_visual_center_xy, table_height).
        movable_table: put the table on a PD-held prismatic joint along its normal (one more
            degree of freedom in the plant, in its own model instance) instead of welding it.
        tilting_table: put the table on two PD-held hinges through the centre of its top,
            about world x (``table_tilt_x``) carrying one about y (``table_tilt_y``), in its own
            model instance (desired state [θ_x, θ_y, θ̇_x, θ̇_y]); the normal with the hinges at
            θ is R_x(θ_x) R_y(θ_y) n (pa_drake.scenario.hinge_normal).
    """
    if not time_step > 0:
        raise ValueError(f"time_step = {time_step!r} must be > 0 (a discrete plant for SAP)")
    config = MultibodyPlantConfig(
        time_step=time_step,
        discrete_contact_approximation="sap",
        contact_model=contact_model,
        contact_surface_representation="polygon",
        adjacent_bodies_collision_filters=True,
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    parser = Parser(plant)
    (arm,) = parser.AddModels(str(ARM_URDF))
    (tool,) = parser.AddModels(str(TOOL_SDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("link_0", arm), RigidTransform())
    flange_frame = plant.GetFrameByName("link_7", arm)
    tool_body = plant.GetBodyByName("tool_body", tool)
    plant.WeldFrames(flange_frame, tool_body.body_frame(), RigidTransform())

    table_geometry = None
    normal = None
    table_instance = None
    table_actuator = None
    table_actuators = []
    if table_height is not None:
        table_height = float(table_height)
        normal = np.asarray(table_normal, dtype=float).reshape(3)
        if not (np.all(np.isfinite(normal)) and np.linalg.norm(normal) > 1e-9):
            raise ValueError(f"table_normal = {table_normal!r} must be a finite non-zero vector")
        normal = normal / np.linalg.norm(normal)
        props = ProximityProperties()
        AddContactMaterial(dissipation=0.0, friction=TABLE_FRICTION, properties=props)
        # SAP adds the two geometries' relaxation times: 0 here leaves the sponge's value.
        props.AddProperty("material", "relaxation_time", 0.0)
        AddRigidHydroelasticProperties(properties=props)
        sx, sy, sz = table_visual_size
        cx, cy = table_visual_center_xy
        # The half-space's z along the normal (identity for a horizontal table).
        R = (
            RotationMatrix()
            if normal[2] > 1.0 - 1e-12
            else RotationMatrix.MakeFromOneVector(normal, 2)
        )
        X_top = RigidTransform(R, [cx, cy, table_height])
        X_visual = X_top.multiply(RigidTransform([0.0, 0.0, -sz / 2]))
        table_body = plant.world_body()
        if movable_table and tilting_table:
            raise ValueError("a table is either movable (a slide) or tilting (hinges)")
        if tilting_table:
            table_instance = plant.AddModelInstance("table")
            pivot = plant.AddFrame(
                FixedOffsetFrame(
                    "table_pivot", plant.world_frame(), RigidTransform([cx, cy, table_height])
                )
            )
            cradle = plant.AddRigidBody(
                "table_cradle",
                table_instance,
                SpatialInertia.SolidBoxWithMass(TILTING_TABLE_CRADLE_MASS, 0.1, 0.1, 0.1),
            )
            table_body = plant.AddRigidBody(
                "table_body",
                table_instance,
                SpatialInertia.SolidBoxWithMass(MOVABLE_TABLE_MASS, sx, sy, sz),
            )
            hinge_x = plant.AddJoint(
                RevoluteJoint("table_tilt_x", pivot, cradle.body_frame(), [1.0, 0.0, 0.0])
            )
            hinge_y = plant.AddJoint(
                RevoluteJoint(
                    "table_tilt_y", cradle.body_frame(), table_body.body_frame(), [0.0, 1.0, 0.0]
                )
            )
            table_actuators = [
                plant.AddJointActuator("table_tilt_x_actuator", hinge_x),
                plant.AddJointActuator("table_tilt_y_actuator", hinge_y),
            ]
            X_top = RigidTransform(R)
            X_visual = X_top.multiply(RigidTransform([0.0, 0.0, -sz / 2]))
        if movable_table:
            table_instance = plant.AddModelInstance("table")
            table_body = plant.AddRigidBody(
                "table_body",
                table_instance,
                SpatialInertia.SolidBoxWithMass(MOVABLE_TABLE_MASS, sx, sy, sz),
            )
            joint = plant.AddJoint(
                PrismaticJoint("table_slide", plant.world_frame(), table_body.body_frame(), normal)
            )
            table_actuator = plant.AddJointActuator("table_actuator", joint)
        table_geometry = plant.RegisterCollisionGeometry(
            table_body, X_top, HalfSpace(), "table_collision", props
        )
        plant.RegisterVisualGeometry(
            table_body, X_visual, Box(sx, sy, sz), "table_visual", np.array([0.55, 0.4, 0.25, 1.0])
        )

    plant.Finalize()
    if table_actuator is not None:
        kp, kd = MOVABLE_TABLE_GAINS
        table_actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    for actuator in table_actuators:
        kp, kd = TILTING_TABLE_GAINS
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))

    # The effort limits parsed from the URDF's <limit effort> are the fact sheet's.
    for i, _name in enumerate(JOINT_NAMES):
        actuator = plant.GetJointActuatorByName(f"motor_{i + 1}", arm)
        actuator.set_effort_limit(float(TORQUE_LIMITS[i]))

    _declare_collision_filters(plant, scene_graph, arm, tool, table_geometry)

    inspector = scene_graph.model_inspector()
    sponge_id = next(
        g
        for g in plant.GetCollisionGeometriesForBody(tool_body)
        if inspector.GetName(g).endswith("sponge_collision")
    )
    handle_frame = plant.GetFrameByName("handle", tool)
    handle_point = handle_frame.GetFixedPoseInBodyFrame().translation().copy()

    return ArmWorld(
        plant=plant,
        scene_graph=scene_graph,
        arm=arm,
        tool=tool,
        tool_frame=plant.GetFrameByName("tool_tip", tool),
        flange_frame=flange_frame,
        handle_body=tool_body,
        handle_point=handle_point,
        torque_limits=TORQUE_LIMITS.copy(),
        position_lower=-POSITION_LIMITS,
        position_upper=POSITION_LIMITS.copy(),
        velocity_limits=VELOCITY_LIMITS.copy(),
        time_step=float(time_step),
        table_height=table_height,
        table_geometry=table_geometry,
        table_normal=normal,
        table_instance=table_instance,
        sponge_geometry=sponge_id,
    )


def _declare_collision_filters(plant, scene_graph, arm, tool, table_geometry):
    """Adjacent links; links 5, 6, 7 and the tool among themselves; table vs base and link 1."""
    links = [plant.GetBodyByName(name, arm) for name in LINK_NAMES]
    tool_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(tool)]
    manager = scene_graph.collision_filter_manager()
    declaration = CollisionFilterDeclaration()
    for a, b in itertools.pairwise(links):
        declaration.ExcludeWithin(plant.CollectRegisteredGeometries([a, b]))
    declaration.ExcludeWithin(plant.CollectRegisteredGeometries(links[5:] + tool_bodies))
    if table_geometry is not None:
        declaration.ExcludeBetween(
            GeometrySet(table_geometry), plant.CollectRegisteredGeometries(links[:2])
        )
    manager.Apply(declaration)


def set_home_pose(arm_world: ArmWorld, plant_context: Context, q: np.ndarray | None = None) -> None:
    """Put the arm at ``q`` (default HOME_Q) at rest in ``plant_context``."""
    plant = arm_world.plant
    plant.SetPositions(plant_context, arm_world.arm, HOME_Q if q is None else np.asarray(q))
    plant.SetVelocities(plant_context, arm_world.arm, np.zeros(NUM_JOINTS))


def set_default_home_pose(arm_world: ArmWorld, q: np.ndarray | None = None) -> None:
    """Make ``q`` (default HOME_Q) the plant's default joint positions (for new contexts)."""
    q = HOME_Q if q is None else np.asarray(q)
    for name, qi in zip(JOINT_NAMES, q, strict=False):
        arm_world.plant.GetJointByName(name, arm_world.arm).set_default_angle(float(qi))


def tool_pose(arm_world: ArmWorld, plant_context: Context) -> RigidTransform:
    """World pose of the ``tool_tip`` frame."""
    return arm_world.tool_frame.CalcPoseInWorld(plant_context)


def home_tool_pose(arm_world: ArmWorld) -> RigidTransform:
    """World pose of the ``tool_tip`` frame at HOME_Q (from a scratch context)."""
    context = arm_world.plant.CreateDefaultContext()
    set_home_pose(arm_world, context)
    return tool_pose(arm_world, context)

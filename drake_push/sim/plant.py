"""The Drake ``MultibodyPlant`` that stands in for the paper's CoppeliaSim scene (SPEC section 6).

Frames and units: world W has z up and the floor surface at z = 0; gravity is
``-9.81 m/s^2`` along W-z. The object frame B sits at the footprint's centroid (an
ellipse's centre), at mid-height, x along the body x axis (an ellipse's semi-axis ``a``,
a rectangle's length); its pose is reported as
``[x, y, yaw]`` in W (m, m, rad): what the pose sensor measures, like motion-capture
markers. The centre of mass is at ``truth.com_offset`` in B (default: at Bo). Robots are
reported by the world x-y position of their cylinder's axis (m). Forces in N, torques in
N m, SI throughout.

Nominal and true parameters (SPEC section 10): the plant is built from the **true**
parameters, :func:`~drake_push.scenario.true_parameters` (``truth`` where given, the
nominal ``object`` / ``friction`` values elsewhere); the controller keeps the nominal
ones. With the default truth the plant is exactly the nominal one (same construction).

Model:

- **Floor**: a compliant hydroelastic ``HalfSpace`` on the world body (top at z = 0), slab
  thickness :data:`FLOOR_SLAB_THICKNESS`, modulus ``plant.floor_hydroelastic_modulus``,
  so pressure = modulus x depth / slab thickness.
- **Patch floor** (``truth.floor_patches.size > 0``, :mod:`drake_push.sim.floor`): the
  half space is replaced by one compliant hydroelastic cube of side ``size`` per patch
  over the region the task can reach (:func:`~drake_push.sim.floor.floor_patch_grid`;
  there is no floor beyond it), top face at z = 0, each with its own friction. Drake's
  compliant box pressure is ``E_cube x (distance to the boundary) / (size / 2)``, so
  below the top face it rises at ``E_cube / (size / 2)`` per metre of depth;
  ``E_cube = modulus x (size / 2) / FLOOR_SLAB_THICKNESS`` makes that the half space's
  ``modulus / FLOOR_SLAB_THICKNESS``: the object sinks to the same depth and meets the
  same pressure (checked in ``tests/test_truth.py``), except in a band as wide as the
  penetration (~40 um) along the patch edges, where the pressure is that of the
  distance to the cube's side. The cube is a compliant ``Convex`` of its 8 corners:
  Drake meshes it as 12 tetrahedra from the faces to the centre, with pressure 0 on the
  boundary and ``E_cube`` at the centre, which for a cube is exactly the box's
  distance field, but the contact surface has fewer polygons than with Drake's
  44-tetrahedron ``Box`` mesh (a step 30 % faster; a thin slab is slower still, its
  medial-axis tetrahedra cut the top layer further). In ``point`` mode the patches are
  ``Box`` es (exact sphere-box point contact). An object over several patches gets one
  contact surface per patch, cut into more polygons than on the half space: the speed
  cost is measured in :mod:`drake_push.sim.floor`.
- **Object**: a free body with the true mass and the true inertia about the vertical
  axis through its centre of mass (``truth.mass``, ``truth.inertia``; default
  ``object.mass``, ``object.inertia``), the centre of mass at ``truth.com_offset`` in B
  at mid-height; the hydroelastic floor then carries the non-uniform pressure that
  balances it. Roll/pitch inertia is a modelling choice: the paper's
  ``J_o = 0.0072 kg m^2`` is not that of a uniform elliptic cylinder of its footprint
  (``m (a^2 + b^2) / 4`` = 0.022 kg m^2 for semi-axes 0.5 x 0.2 m, 0.0054 for 0.25 x 0.10),
  so the lamina's ``Ixx + Iyy = Izz`` relation cannot be kept with a real footprint. We
  use ``Ixx = Iyy = Izz / 2 + m h^2 / 12``, which satisfies the triangle inequality and is
  the elliptic-cylinder formula with the planar part scaled to match ``Izz``. Collision
  geometry: the OBJ of :mod:`drake_push.sim.mesh` as a *rigid* hydroelastic ``Mesh``
  whose bottom face is ``plant.mesh_rings`` rings deep, so the floor contact is a
  distributed pressure patch and the friction follows a real limit surface (validated in
  ``tests/test_plant.py``).
- **Robots**: model instances ``robot_0 .. robot_{n-1}``, each a light carriage on a
  world-fixed ``PrismaticJoint`` along W-x followed by the robot body on a
  ``PrismaticJoint`` along W-y. The robot body carries a ``Cylinder`` of radius
  ``robots.radius`` and height :data:`ROBOT_HEIGHT_FRACTION` x ``object.height``, centred at
  the object's mid-height: it touches the object's side, never the floor (robot-floor
  collisions are filtered out as well). Both joints carry a ``JointActuator`` with effort
  limit ``plant.robot_effort_limit`` and PD gains ``kp = 0``, ``kd = plant.robot_damping``:
  fed through ``plant.get_desired_state_input_port(robot_instance)`` with layout
  ``[q_x, q_y, v_x, v_y]`` (only the velocities matter), each robot is a velocity servo,
  i.e. a single integrator (paper eq. 1) whose force is ``kd (v_d - v)``, clipped to the
  effort limit. If the desired-state port is left unconnected Drake disarms the servo and
  the robot coasts. A robot pushing the object at steady state therefore moves at
  ``v_d - f / kd``: with ``kd = 50 N s/m`` one robot commanded at 0.06 m/s pushes the
  paper's object (``mu_f m g = 1.77 N``) at 0.025 m/s, and at standstill it pushes with at
  most ``kd |v_d|``.
- **Contact**: object-floor is hydroelastic (rigid mesh on compliant floor); robots carry
  point-contact properties only, so with ``hydroelastic_with_fallback`` the robot-object
  and robot-robot pairs use point contact. Under strict ``hydroelastic`` the robots get a
  compliant hydroelastic cylinder instead (strict mode rejects point-contact pairs).
  Under ``point``, point contact of the flat-bottomed mesh (Drake uses its convex hull)
  with the floor is a single point on the rim that jumps from vertex to vertex: the
  object rocks, creeps into the floor by millimetres and the friction is wrong by
  factors. So in ``point`` mode the mesh does not touch the floor; instead
  ``mesh_rings x`` :data:`POINT_CONTACT_SECTORS` small spheres at the centroids of an
  exact polar partition of the ellipse, or of the polygon's bottom-face mesh
  (:func:`~drake_push.sim.mesh.footprint_cells`)
  do, each with a point-contact stiffness proportional to its cell's area (total
  :func:`floor_vertical_stiffness`, the same as the hydroelastic floor's), which
  reproduces a uniform pressure and hence the same limit surface.
- **Friction**: Drake combines per-geometry coefficients as ``2 mu1 mu2 / (mu1 + mu2)``;
  :func:`geometry_friction` chooses per-geometry values so that the *pairs* get the true
  object-floor and robot-object coefficients (``truth.object_floor`` /
  ``truth.robot_object``, default ``friction.*``). On a patch floor the object's
  geometry keeps that coefficient and each patch cube gets
  :func:`~drake_push.sim.floor.patch_geometry_friction` of its patch's pair value, so the
  object-patch pair meets :func:`~drake_push.sim.floor.patch_friction` and the
  robot-object pair is unchanged. The ``point``-mode contact spheres touch the patch
  boxes the same way (a sphere within ~0.3 mm, ``sqrt(2 radius depth)``, of a patch edge
  touches both boxes, the neighbour's at its edge).
- **Discrete contact approximation**: ``lagged`` (Drake 1.51's default) unless the caller
  asks otherwise. SAP (and ``similar``) show Drake's documented "gliding" artefact, and
  here it is gross: a sliding object gets a spurious separation velocity of about
  ``mu_f |v_t|``, so it hops off the floor (0.5 mm at 0.15 m/s), the per-step friction is
  several times too large and then zero, and the mean spin torque is 40-70 % too large
  (see ``tests/test_plant.py``). ``lagged`` reproduces the analytic uniform-pressure limit
  surface to 0.2 % (0.6 % in ``point`` mode), and a robot pushing the object at steady
  state meets exactly ``mu_f m g``.
- **Dissipation**: Hunt-Crossley ``plant.floor_dissipation`` [s/m] on every contact
  material (used by ``lagged`` and ``similar``; SAP ignores it and uses a linear
  Kelvin-Voigt model with Drake's default relaxation time).
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddCompliantHydroelasticPropertiesForHalfSpace,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    Convex,
    Cylinder,
    GeometryId,
    GeometrySet,
    HalfSpace,
    Mesh,
    ProximityProperties,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    ModelInstanceIndex,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    RigidBody,
    RotationalInertia,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import DiagramBuilder

from drake_push.errors import ConfigError
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import Scenario, true_parameters
from drake_push.sim.floor import floor_patch_grid, patch_friction, patch_geometry_friction
from drake_push.sim.mesh import footprint_cells, object_mesh_path

GRAVITY = 9.81  # [m/s^2]
FLOOR_SLAB_THICKNESS = 1.0  # compliant floor slab: pressure = modulus * depth / thickness [m]
INITIAL_PENETRATION = 2e-5  # the object starts this far into the floor (SPEC pitfall) [m]
MESH_SECTORS = 48  # angular samples of the object's bottom-face mesh [-]
ROBOT_HEIGHT_FRACTION = 0.8  # robot cylinder height / object height [-]
CARRIAGE_MASS = 1e-3  # the intermediate x-carriage body of each robot [kg]
DISCRETE_CONTACT_APPROXIMATION = "lagged"  # see the module docstring for why not "sap"
# The floor's point stiffness is effectively rigid, so that in "point" mode the compliance
# of a floor contact is that of the object's contact spheres (Drake puts the two in series).
POINT_STIFFNESS_FLOOR = 1.0e9  # [N/m]
POINT_STIFFNESS_OBJECT = 2.0e4  # the object mesh, for robot contacts [N/m]
POINT_STIFFNESS_ROBOT = 2.0e4  # a robot; robot-object pairs get 1e4 N/m in series [N/m]
POINT_CONTACT_SECTORS = 16  # "point" mode: angular cells of the object's contact spheres [-]
POINT_CONTACT_SPHERE_RADIUS = 1e-3  # "point" mode: radius of the object's contact spheres [m]
ROBOT_HYDROELASTIC_MODULUS = 1.0e7  # robots' modulus, strict "hydroelastic" mode only [Pa]


class _DropDeformableHalfSpaceWarning(logging.Filter):
    """Drops Drake's warning that a half space cannot touch *deformable* bodies, which it
    logs for every context of a plant with a HalfSpace; this plant has no deformables."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "half spaces are not currently supported for deformable" not in record.getMessage()


logging.getLogger("drake").addFilter(_DropDeformableHalfSpaceWarning())


@dataclass
class PlantHandles:
    """Everything downstream code needs to address the plant's parts."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    object_instance: ModelInstanceIndex
    object_body: RigidBody
    object_geometry: GeometryId  # the object's collision mesh (its robot contacts use it)
    robot_instances: list[ModelInstanceIndex]  # one per robot, "robot_0", ...
    robot_bodies: list[RigidBody]  # the cylinder body of each robot
    robot_geometries: list[GeometryId]  # the robots' collision geometries
    floor_geometry: GeometryId  # the half space, or the first patch cube of a patch floor
    # (x joint, y joint) of each robot; their translations are the robot's world x, y [m].
    robot_joints: list[tuple[PrismaticJoint, PrismaticJoint]] = field(default_factory=list)
    # differential robots: each robot's heading joint (about W-z; angle = heading [rad])
    robot_yaw_joints: list[RevoluteJoint] = field(default_factory=list)
    object_height: float = 0.0  # prism height [m]
    # The object's geometries that touch the floor: [object_geometry], or the contact
    # spheres under contact_model "point".
    object_floor_geometries: list[GeometryId] = field(default_factory=list)
    # Every floor geometry: [floor_geometry], or one cube per patch.
    floor_geometries: list[GeometryId] = field(default_factory=list)
    # Patch floor only: geometry -> (i, j) patch index, and -> object-patch pair friction.
    floor_patch_index: dict[GeometryId, tuple[int, int]] = field(default_factory=dict)
    floor_patch_friction: dict[GeometryId, float] = field(default_factory=dict)


def geometry_friction(
    mu_floor_pair: float,
    mu_robot_pair: float,
    *,
    fields: tuple[str, str] = ("friction.object_floor", "friction.robot_object"),
) -> tuple[float, float, float]:
    """Per-geometry friction coefficients ``(floor, object, robot)`` for the wanted pairs.

    Drake combines two geometries' coefficients as ``mu = 2 mu1 mu2 / (mu1 + mu2)``, which
    reaches a pair value ``p`` from a geometry of coefficient ``mu_o`` iff ``p < 2 mu_o``,
    with the other geometry's ``p mu_o / (2 mu_o - p)``. The object's coefficient is shared
    by both pairs:

    - ``mu_robot_pair < 2 mu_floor_pair`` (the paper's and most cases): floor = object =
      ``mu_floor_pair`` and the robot's ``mu_r = mu_robot_pair mu_f / (2 mu_f -
      mu_robot_pair)`` (SPEC 6's example: 0.6, 0.6, 0.12);
    - otherwise the object gets ``max(mu_floor_pair, mu_robot_pair)``, above half of
      either pair, and the floor and the robot their solutions against it.

    So every pair of a positive object-floor and a non-negative robot-object coefficient
    is reachable. Raises :class:`~drake_push.errors.ConfigError` (a ``ValueError``) naming
    the scenario field (``fields``: the floor pair's, the robot pair's) for a
    non-positive floor pair, a negative robot pair or a non-finite value.
    """
    mu_f, mu = float(mu_floor_pair), float(mu_robot_pair)
    floor_field, robot_field = fields
    if not (math.isfinite(mu_f) and mu_f > 0):
        raise ConfigError(floor_field, f"must be > 0, got {mu_floor_pair}")
    if not (math.isfinite(mu) and mu >= 0):
        raise ConfigError(robot_field, f"must be >= 0, got {mu_robot_pair}")
    if mu < 2 * mu_f:
        return mu_f, mu_f, mu * mu_f / (2 * mu_f - mu)
    mu_o = max(mu_f, mu)
    return mu_f * mu_o / (2 * mu_o - mu_f), mu_o, mu * mu_o / (2 * mu_o - mu)


def floor_vertical_stiffness(scenario: Scenario) -> float:
    """Vertical stiffness of the object on the hydroelastic floor, ``E A / slab`` [N/m].

    The floor's pressure is ``E depth / slab_thickness``, so a flat face of area
    ``A`` (the shape's: ``pi a b`` for an ellipse) sinks ``m g / (E A / slab)`` (37.5 um
    for the paper's object).
    """
    area = make_shape(scenario.object).area
    return scenario.plant.floor_hydroelastic_modulus * area / FLOOR_SLAB_THICKNESS


def _object_inertia(
    mass: float, izz: float, height: float, com_offset=(0.0, 0.0)
) -> SpatialInertia:
    """Spatial inertia of the object about Bo, in B: central inertia ``diag(ixx, ixx,
    izz)`` (see the module docstring) at the centre of mass ``[com_offset, 0]`` in B."""
    ixx = 0.5 * izz + mass * height**2 / 12.0
    p_BoBcm = np.array([float(com_offset[0]), float(com_offset[1]), 0.0])
    return SpatialInertia.MakeFromCentralInertia(mass, p_BoBcm, RotationalInertia(ixx, ixx, izz))


def plant_config(
    scenario: Scenario, discrete_contact_approximation: str = DISCRETE_CONTACT_APPROXIMATION
) -> MultibodyPlantConfig:
    """The discrete plant's settings: ``plant.time_step``, ``plant.contact_model`` and the
    discrete contact approximation (the loop's plant and the contact bench)."""
    cfg = scenario.plant
    return MultibodyPlantConfig(
        time_step=cfg.time_step,
        contact_model=cfg.contact_model,
        discrete_contact_approximation=discrete_contact_approximation,
    )


def add_object_collision(plant: MultibodyPlant, body, scenario: Scenario, mu_object: float):
    """The object's rigid hydroelastic prism mesh (over its shape) on ``body``, with friction
    coefficient ``mu_object`` (per geometry): returns its ``GeometryId`` and the mesh
    path (the loop's plant and the contact bench)."""
    obj, cfg = scenario.object, scenario.plant
    mesh_path = object_mesh_path(make_shape(obj), obj.height, cfg.mesh_rings, MESH_SECTORS)
    props = ProximityProperties()
    AddRigidHydroelasticProperties(props)
    AddContactMaterial(
        dissipation=cfg.floor_dissipation,
        point_stiffness=POINT_STIFFNESS_OBJECT,
        friction=CoulombFriction(mu_object, mu_object),
        properties=props,
    )
    geometry = plant.RegisterCollisionGeometry(
        body, RigidTransform(), Mesh(str(mesh_path)), "object_collision", props
    )
    return geometry, mesh_path


def add_pushing_plant(
    builder: DiagramBuilder,
    scenario: Scenario,
    *,
    discrete_contact_approximation: str = DISCRETE_CONTACT_APPROXIMATION,
) -> PlantHandles:
    """Adds the finalised plant (floor, object, ``robots.count`` robots) to ``builder``.

    The plant is discrete (``plant.time_step``) with ``plant.contact_model`` and the given
    discrete contact approximation (``lagged`` by default; ``sap``, ``similar`` possible,
    see the module docstring). It uses the true parameters (``scenario.truth``, see the
    module docstring). Nothing is connected: the caller feeds each robot's
    ``get_desired_state_input_port(robot_instance)`` (``[q_x, q_y, v_x, v_y]``, W, m and m/s)
    and may leave the actuation (feed-forward) ports unconnected (zero).
    """
    obj, robots, cfg = scenario.object, scenario.robots, scenario.plant
    true, truth = true_parameters(scenario), scenario.truth
    plant, scene_graph = AddMultibodyPlant(
        plant_config(scenario, discrete_contact_approximation), builder
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -GRAVITY])
    mu_floor, mu_object, mu_robot = geometry_friction(
        true.object_floor,
        true.robot_object,
        fields=(
            "friction.object_floor" if truth.object_floor is None else "truth.object_floor",
            "friction.robot_object" if truth.robot_object is None else "truth.robot_object",
        ),
    )
    world = plant.world_body()

    patch_index, patch_mu = {}, {}
    if truth.floor_patches.size > 0:
        patch_index, patch_mu = _add_patch_floor(plant, scenario, true.object_floor, mu_object)
        floor_geometries = list(patch_index)
    else:
        # Floor: HalfSpace's outward normal is its frame's +z, boundary through its origin.
        floor_props = ProximityProperties()
        AddCompliantHydroelasticPropertiesForHalfSpace(
            FLOOR_SLAB_THICKNESS, cfg.floor_hydroelastic_modulus, floor_props
        )
        AddContactMaterial(
            dissipation=cfg.floor_dissipation,
            point_stiffness=POINT_STIFFNESS_FLOOR,
            friction=CoulombFriction(mu_floor, mu_floor),
            properties=floor_props,
        )
        floor_geometries = [
            plant.RegisterCollisionGeometry(
                world, RigidTransform(), HalfSpace(), "floor", floor_props
            )
        ]

    # Object.
    object_instance = plant.AddModelInstance("object")
    object_body = plant.AddRigidBody(
        "object",
        object_instance,
        _object_inertia(true.mass, true.inertia, obj.height, true.com_offset),
    )
    object_geometry, mesh_path = add_object_collision(plant, object_body, scenario, mu_object)
    object_floor_geometries = [object_geometry]
    if cfg.contact_model == "point":
        object_floor_geometries = _add_contact_spheres(plant, object_body, scenario, mu_object)
    plant.RegisterVisualGeometry(
        object_body,
        RigidTransform(),
        Mesh(str(mesh_path)),
        "object_visual",
        np.array([0.9, 0.6, 0.2, 1.0]),
    )

    # Robots.
    base_frame = plant.AddFrame(
        FixedOffsetFrame("robot_base", world.body_frame(), RigidTransform([0, 0, 0.5 * obj.height]))
    )
    robot_instances, robot_bodies, robot_geometries, robot_joints = [], [], [], []
    robot_yaw_joints = []
    for i in range(robots.count):
        robot = add_robot(plant, scenario, i, base_frame, mu_robot)
        robot_instances.append(robot.instance)
        robot_bodies.append(robot.body)
        robot_geometries.append(robot.geometry)
        robot_joints.append(robot.joints)
        if robot.yaw_joint is not None:
            robot_yaw_joints.append(robot.yaw_joint)

    # Robots never touch the floor; filtering the pair also keeps it out of the narrow phase.
    filters = CollisionFilterDeclaration()
    floor_set = GeometrySet(floor_geometries)
    if robot_geometries:
        filters.ExcludeBetween(floor_set, GeometrySet(robot_geometries))
    if cfg.contact_model == "point":  # only the contact spheres touch the floor
        filters.ExcludeBetween(floor_set, GeometrySet(object_geometry))
        if robot_geometries:
            filters.ExcludeBetween(
                GeometrySet(object_floor_geometries), GeometrySet(robot_geometries)
            )
    scene_graph.collision_filter_manager().Apply(filters)

    plant.Finalize()
    return PlantHandles(
        plant=plant,
        scene_graph=scene_graph,
        object_instance=object_instance,
        object_body=object_body,
        object_geometry=object_geometry,
        robot_instances=robot_instances,
        robot_bodies=robot_bodies,
        robot_geometries=robot_geometries,
        floor_geometry=floor_geometries[0],
        robot_joints=robot_joints,
        robot_yaw_joints=robot_yaw_joints,
        object_height=obj.height,
        object_floor_geometries=object_floor_geometries,
        floor_geometries=floor_geometries,
        floor_patch_index=patch_index,
        floor_patch_friction=patch_mu,
    )


class RobotHandles(NamedTuple):
    """One robot's parts in the plant (:func:`add_robot`)."""

    instance: object  # ModelInstanceIndex
    body: object  # the bumper's RigidBody (its origin the axle centre, mid-height)
    geometry: object  # its collision GeometryId
    joints: tuple  # (x, y) PrismaticJoints
    yaw_joint: object | None  # the heading RevoluteJoint (differential robots)


def add_robot(plant: MultibodyPlant, scenario: Scenario, i: int, base_frame, mu_robot: float):
    """Adds robot ``i`` (``robots.drive``: an x-y joint chain, plus the heading for
    differential robots, with their servos) to an unfinalised ``plant``: a cylinder of
    ``robots.radius`` on ``base_frame`` (at the object's mid-height), friction
    coefficient ``mu_robot`` (per geometry). The loop's plant and the contact bench
    (:mod:`drake_push.sim.contact_bench`) build their robots with it."""
    cfg, robots, obj = scenario.plant, scenario.robots, scenario.object
    robot_height = ROBOT_HEIGHT_FRACTION * obj.height
    robot_inertia = SpatialInertia(
        cfg.robot_mass,
        np.zeros(3),
        UnitInertia.SolidCylinder(robots.radius, robot_height, [0.0, 0.0, 1.0]),
    )
    carriage_inertia = SpatialInertia(CARRIAGE_MASS, np.zeros(3), UnitInertia.SolidSphere(0.01))
    differential = robots.drive == "differential"
    name = f"robot_{i}"
    instance = plant.AddModelInstance(name)
    carriage = plant.AddRigidBody(f"{name}_carriage", instance, carriage_inertia)
    body = plant.AddRigidBody(name, instance, robot_inertia)
    joint_x = plant.AddJoint(
        PrismaticJoint(f"{name}_x", base_frame, carriage.body_frame(), [1.0, 0.0, 0.0])
    )
    if differential:
        # x, y, then the heading: the servo layout is [x, y, yaw, v_x, v_y, omega]
        turntable = plant.AddRigidBody(f"{name}_turntable", instance, carriage_inertia)
        joint_y = plant.AddJoint(
            PrismaticJoint(
                f"{name}_y", carriage.body_frame(), turntable.body_frame(), [0.0, 1.0, 0.0]
            )
        )
        joint_yaw = plant.AddJoint(
            RevoluteJoint(f"{name}_yaw", turntable.body_frame(), body.body_frame(), [0.0, 0.0, 1.0])
        )
        gains = differential_servo_gains(scenario)
        # force limits per world axis [N]; the two wheels' torque limit [N m]
        limits = (cfg.robot_effort_limit,) * 2 + (
            cfg.robot_effort_limit * 0.5 * robots.axle_length,
        )
        for joint, (kp, kd), limit in zip(
            (joint_x, joint_y, joint_yaw), gains, limits, strict=True
        ):
            actuator = plant.AddJointActuator(joint.name(), joint, limit)
            actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    else:
        joint_y = plant.AddJoint(
            PrismaticJoint(f"{name}_y", carriage.body_frame(), body.body_frame(), [0.0, 1.0, 0.0])
        )
        for joint in (joint_x, joint_y):
            actuator = plant.AddJointActuator(joint.name(), joint, cfg.robot_effort_limit)
            actuator.set_controller_gains(PdControllerGains(p=0.0, d=cfg.robot_damping))
    props = ProximityProperties()
    if cfg.contact_model == "hydroelastic":
        AddCompliantHydroelasticProperties(0.5 * robots.radius, ROBOT_HYDROELASTIC_MODULUS, props)
    AddContactMaterial(
        dissipation=cfg.floor_dissipation,
        point_stiffness=POINT_STIFFNESS_ROBOT,
        friction=CoulombFriction(mu_robot, mu_robot),
        properties=props,
    )
    cylinder = Cylinder(robots.radius, robot_height)
    geometry = plant.RegisterCollisionGeometry(
        body, RigidTransform(), cylinder, f"{name}_collision", props
    )
    plant.RegisterVisualGeometry(
        body, RigidTransform(), cylinder, f"{name}_visual", np.array([0.2, 0.4, 0.9, 1.0])
    )
    if differential:  # a nose on the bumper ring shows the heading (body +x)
        plant.RegisterVisualGeometry(
            body,
            RigidTransform([0.8 * robots.radius, 0.0, 0.5 * robot_height]),
            Box(0.4 * robots.radius, 0.2 * robots.radius, 0.1 * robot_height),
            f"{name}_heading",
            np.array([0.9, 0.9, 0.9, 1.0]),
        )
    return RobotHandles(
        instance, body, geometry, (joint_x, joint_y), joint_yaw if differential else None
    )


def _add_patch_floor(
    plant: MultibodyPlant, scenario: Scenario, mu_f_true: float, mu_object: float
) -> tuple[dict[GeometryId, tuple[int, int]], dict[GeometryId, float]]:
    """One compliant hydroelastic cube per patch of
    :func:`~drake_push.sim.floor.floor_patch_grid`, top face at z = 0, with the
    half space's pressure gradient (see the module docstring) and the friction that
    makes the object-patch pair meet :func:`~drake_push.sim.floor.patch_friction`.
    Returns ``geometry -> (i, j)`` and ``geometry -> pair coefficient``."""
    patches, cfg = scenario.truth.floor_patches, scenario.plant
    i_range, j_range = floor_patch_grid(scenario)
    size = patches.size
    modulus = cfg.floor_hydroelastic_modulus / FLOOR_SLAB_THICKNESS * (0.5 * size)
    if cfg.contact_model == "point":  # exact sphere-box point contact
        cube = Box(size, size, size)
    else:  # the same pressure field as a Box, from 12 tetrahedra instead of 44
        corners = 0.5 * size * np.array(list(itertools.product((-1.0, 1.0), repeat=3))).T
        cube = Convex(corners, "floor_patch")
    world = plant.world_body()
    index, pair_mu = {}, {}
    for i in i_range:
        for j in j_range:
            mu_pair = patch_friction(mu_f_true, patches, i, j)
            mu_patch = patch_geometry_friction(mu_pair, mu_object)
            props = ProximityProperties()
            AddCompliantHydroelasticProperties(size, modulus, props)
            AddContactMaterial(
                dissipation=cfg.floor_dissipation,
                point_stiffness=POINT_STIFFNESS_FLOOR,
                friction=CoulombFriction(mu_patch, mu_patch),
                properties=props,
            )
            X_WP = RigidTransform([(i + 0.5) * size, (j + 0.5) * size, -0.5 * size])
            geometry = plant.RegisterCollisionGeometry(
                world, X_WP, cube, f"floor_patch_{i}_{j}", props
            )
            index[geometry], pair_mu[geometry] = (i, j), mu_pair
    return index, pair_mu


def _add_contact_spheres(
    plant: MultibodyPlant, body: RigidBody, scenario: Scenario, mu_object: float
) -> list[GeometryId]:
    """Area-weighted point-contact spheres on the object's bottom face ("point" mode).

    Each sphere touches the plane z = -height/2 of B from above, at the centroid of one
    cell of :func:`~drake_push.sim.mesh.footprint_cells`; its point stiffness is the
    cell's share of :func:`floor_vertical_stiffness`, so a flat object presses with
    uniform pressure.
    """
    obj, cfg = scenario.object, scenario.plant
    centroids, areas = footprint_cells(make_shape(obj), cfg.mesh_rings, POINT_CONTACT_SECTORS)
    k_total = floor_vertical_stiffness(scenario)
    z = -0.5 * obj.height + POINT_CONTACT_SPHERE_RADIUS
    geometries = []
    for i, ((x, y), area) in enumerate(zip(centroids, areas, strict=True)):
        props = ProximityProperties()
        AddContactMaterial(
            dissipation=cfg.floor_dissipation,
            point_stiffness=k_total * area / areas.sum(),
            friction=CoulombFriction(mu_object, mu_object),
            properties=props,
        )
        geometries.append(
            plant.RegisterCollisionGeometry(
                body,
                RigidTransform([x, y, z]),
                Sphere(POINT_CONTACT_SPHERE_RADIUS),
                f"object_contact_{i}",
                props,
            )
        )
    return geometries


def set_initial_state(
    plant: MultibodyPlant,
    plant_context,
    handles: PlantHandles,
    object_pose_xyt,
    robot_positions,
    robot_headings=None,
) -> None:
    """Places the object and robots at rest.

    ``object_pose_xyt = [x, y, yaw]`` of B in W (m, m, rad); the object is set flat with its
    bottom face :data:`INITIAL_PENETRATION` below the floor (Drake aborts when a rigid mesh's
    vertices lie exactly on a compliant half space's boundary). ``robot_positions`` is
    ``(n, 2)``, the robots' world x-y [m]; ``robot_headings`` (n,) [rad] the
    differential robots' headings (default 0; ignored for holonomic robots). All
    velocities are set to zero.
    """
    positions = np.asarray(robot_positions, dtype=float)
    if positions.shape != (len(handles.robot_joints), 2):
        raise ValueError(
            f"robot_positions must be ({len(handles.robot_joints)}, 2), got {positions.shape}"
        )
    x, y, yaw = (float(v) for v in np.asarray(object_pose_xyt, dtype=float).reshape(3))
    z = 0.5 * handles.object_height - INITIAL_PENETRATION
    X_WB = RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z])
    plant.SetFreeBodyPose(plant_context, handles.object_body, X_WB)
    plant.SetVelocities(plant_context, np.zeros(plant.num_velocities()))
    for (joint_x, joint_y), (px, py) in zip(handles.robot_joints, positions, strict=True):
        joint_x.set_translation(plant_context, px)
        joint_y.set_translation(plant_context, py)
    if handles.robot_yaw_joints:
        headings = np.zeros(len(handles.robot_yaw_joints))
        if robot_headings is not None:
            headings = np.asarray(robot_headings, dtype=float).reshape(-1)
        for joint, heading in zip(handles.robot_yaw_joints, headings, strict=True):
            joint.set_angle(plant_context, float(heading))


def object_pose_xyt(plant: MultibodyPlant, plant_context, handles: PlantHandles) -> np.ndarray:
    """The object's planar pose ``[x, y, yaw]`` in W (m, m, rad; yaw in (-pi, pi])."""
    X_WB = plant.EvalBodyPoseInWorld(plant_context, handles.object_body)
    R = X_WB.rotation().matrix()
    p = X_WB.translation()
    return np.array([p[0], p[1], math.atan2(R[1, 0], R[0, 0])])


def robot_positions(plant: MultibodyPlant, plant_context, handles: PlantHandles) -> np.ndarray:
    """The robots' world x-y positions, ``(n, 2)`` [m]."""
    return np.array(
        [
            [joint_x.get_translation(plant_context), joint_y.get_translation(plant_context)]
            for joint_x, joint_y in handles.robot_joints
        ]
    ).reshape(-1, 2)


def differential_servo_gains(scenario: Scenario) -> tuple[tuple[float, float], ...]:
    """``((kp, kd) of the x joint, of the y joint, of the heading joint)`` for
    differential robots (:class:`~drake_push.sim.wheels.WheelDrive` feeds them).

    The x-y servos are springs of stiffness ``k_lat = plant.wheel_lateral_stiffness`` to
    the desired position plus dampers ``k_d - k_lat dt`` (``k_d = plant.robot_damping``,
    ``dt = plant.time_step``). The wheel drive sets the desired position one step of the
    wheels' motion ahead along the heading and on the robot's no-slip line sideways, so
    Drake's implicit servo force is ``k_d (v_d - v)`` along the heading (the wheel motors,
    as for a holonomic robot) and ``k_lat`` (no-slip line) ``+ k_d`` (velocity) across
    it (the tyres). The heading servo is the two wheel motors' torque: ``kp = 0``, ``kd =
    k_t a^2 / 4`` for axle length ``a`` (each wheel a ``k_t / 2`` servo at ``a / 2``),
    ``k_t = plant.wheel_turn_damping`` (default ``k_d``).
    Effort limits: ``plant.robot_effort_limit`` on each world axis (motors and tyres
    share it) and ``robot_effort_limit x a / 2`` on the heading (each wheel at half the
    force limit, ``a / 2`` from the centre).
    """
    cfg, robots = scenario.plant, scenario.robots
    k_lat, k_d = cfg.wheel_lateral_stiffness, cfg.robot_damping
    translation = (k_lat, k_d - k_lat * cfg.time_step)
    k_turn = cfg.wheel_turn_damping if cfg.wheel_turn_damping > 0 else k_d
    return translation, translation, (0.0, k_turn * robots.axle_length**2 / 4.0)

"""Scenario schema: every parameter of a run, loaded from YAML with ``yaml_load_typed``.

Named scenarios live in ``diagrams/<name>.yaml``. Every field carries its unit. Unknown
keys and wrong types are rejected by the loader; :func:`validate` then checks ranges and
raises :class:`~drake_push.errors.ConfigError` naming the offending key.
"""

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_push.errors import ConfigError

DIAGRAMS_DIR = Path(__file__).resolve().parent.parent / "diagrams"

SOLVERS = ("snopt", "ipopt")
QP_SOLVERS = ("clarabel", "osqp", "nnls")  # the allocator's (systems/allocator.py)
# differential robots' contact laws (systems/robot_controller.py)
DIFFERENTIAL_LAWS = ("centre", "at_b", "heading", "twist")
ROBOT_FEEDFORWARDS = ("task", "twist")
ALLOCATOR_WEIGHTS = ("auto", "motion", "wrench")
DIFFERENTIAL_PLACES = ("shared", "follow", "rolling")  # controller.differential_places
HOLONOMIC_PLACES = ("auto", "follow", "plan")  # controller.holonomic_places
GAP_CONSTRAINTS = ("angular", "clearance")
TASK_KINDS = ("bspline", "polynomial", "piecewise_linear")
CONTACT_MODELS = ("hydroelastic_with_fallback", "hydroelastic", "point")
DRIVES = ("holonomic", "differential")  # robots.drive
MAX_SEGMENTS = 20  # optimizer.segments and max_segments at most


@dataclass
class ObjectConfig:
    """The pushed object: a convex prism (SPEC section 2), its outline chosen by ``shape``
    (:mod:`drake_push.model.shape_factory`): ``ellipse`` (``semi_axis_a``, ``semi_axis_b``),
    ``rectangle`` (``size``) or ``polygon`` (``vertices``, re-centred on their footprint's
    centroid), corners of the last two rounded by ``corner_radius``."""

    shape: str = "ellipse"  # ellipse | rectangle | polygon
    semi_axis_a: float = 0.25  # ellipse: semi-axis along the body x axis [m]
    semi_axis_b: float = 0.10  # ellipse: semi-axis along the body y axis [m]
    size: list[float] = field(default_factory=list)  # rectangle: [length (B-x), width (B-y)] [m]
    # polygon: [[x, y], ...] corners in the body frame [m], convex, counter-clockwise
    vertices: list[list[float]] = field(default_factory=list)
    corner_radius: float = 0.0  # rectangle, polygon: corner rounding inside the outline [m]
    height: float = 0.05  # prism height [m]
    mass: float = 0.3  # [kg]
    # moment of inertia about the vertical axis through the CoM [kg m^2]; null = the
    # uniform lamina's, from the shape
    inertia: float | None = 0.0072


@dataclass
class RobotsConfig:
    """The pushing robots: discs that behave as single integrators (paper eq. 1).

    ``drive: holonomic`` (the default) moves each bumper centre with the commanded
    velocity through x-y velocity servos. ``drive: differential`` gives each robot the
    paper's e-puck drive: a heading, two wheels ``axle_length`` apart that cannot slip
    sideways, and input-output feedback linearisation of the point ``control_point``
    ahead of the axle (SPEC 5, :mod:`drake_push.systems.differential_drive`).
    """

    count: int = 3  # number of robots n [-]
    radius: float = 0.05  # bumper radius r [m]
    max_speed: float = 0.13  # top speed, |u_i| is saturated here [m/s]
    # the acceleration a robot can reach its contact's speed with, used by the start and
    # end check of drake_push/feasibility.py [m/s^2]. The default is the simulated robots':
    # from rest, commanded at max_speed, the plant's velocity servo pushes with
    # plant.robot_damping x max_speed = 6.5 N (under the 20 N effort limit); less a
    # third of the paper's object's floor friction (0.59 N), over the robot's 0.2 kg plus
    # a third of the object's 0.3 kg, that is 19.7 m/s^2. Real e-pucks: measure it.
    max_acceleration: float = 20.0
    drive: str = "holonomic"  # holonomic | differential
    wheel_radius: float = 0.0205  # differential: e-puck wheel radius [m]
    axle_length: float = 0.053  # differential: distance between the wheels [m]
    max_wheel_speed: float = 0.0  # differential: [rad/s]; 0 = max_speed / wheel_radius
    control_point: float = 0.01  # differential: d, the linearised point ahead of the axle [m]


@dataclass
class FrictionConfig:
    """Friction coefficients of the contact pairs (SPEC section 6)."""

    object_floor: float = 0.6  # mu_f, object-floor [-]
    robot_object: float = 0.2  # mu, robot-object [-]
    v_eps: float = 1e-3  # limit-surface speed regulariser (SPEC section 3) [m/s]
    gamma: str = "paper"  # limit surface's gamma: paper (sqrt(J/m)) | footprint (SPEC 3)


@dataclass
class TaskConfig:
    """The desired object trajectory x_d(t) = [x, y, theta](t), t in [0, duration].

    ``kind`` selects how ``points`` / ``coefficients_*`` are read:

    - ``bspline``: ``points`` are the control points [m] of a clamped uniform B-spline
      of the given ``order`` (degree + 1);
    - ``polynomial``: ``x(s) = sum_k coefficients_x[k] s^k`` (and the same for y) with
      normalised time ``s = t / duration`` [m];
    - ``piecewise_linear``: ``points`` are waypoints [m] joined by straight segments
      traversed at constant speed.
    """

    kind: str = "bspline"  # bspline | polynomial | piecewise_linear
    duration: float = 40.0  # task duration T [s]
    points: list[list[float]] = field(default_factory=list)  # [[x, y], ...] in W [m]
    order: int = 4  # B-spline order (degree + 1) [-]
    coefficients_x: list[float] = field(default_factory=list)  # polynomial x(s) [m]
    coefficients_y: list[float] = field(default_factory=list)  # polynomial y(s) [m]
    orientation: float = 0.0  # desired object orientation, held constant [rad]
    # start and end at rest (drake_push/tasks.py): the path time-scaled so that its speed
    # blends from 0 to the task's own over the first ramp seconds and back to 0 over the
    # last; the reference then lasts duration + ramp, and the task clock and every metric
    # follow it; 0 = off, the task as written [s], in [0, duration]
    ramp: float = 0.0


@dataclass
class OptimizerConfig:
    """The offline contact-placement program (SPEC section 4, paper eq. 6-9)."""

    knots: int = 100  # number of time steps N [-]
    q_position: float = 1.0e4  # tracking weight on x and y [1/m^2]
    # weight on theta [1/rad^2]; 0 = q_position a^2 (scale-free, holds the orientation) for
    # holonomic robots; for differential ones that, or the paper's q_position x 1e-4 m^2
    # (turns the object with its path) where holding would move a contact past the
    # holdable angle on a turn (planning/no_slip.py)
    q_orientation: float = 0.0
    r_effort: float = 1.0  # weight on the cone coefficients Lambda [1/N^2]
    v_ref: float = 0.0  # limit-surface linearisation speed; 0 = the task's mean speed [m/s]
    solver: str = "snopt"  # snopt | ipopt
    gap_constraint: str = "clearance"  # angular (paper eq. 8) | clearance (exact, SPEC 4)
    min_angular_gap: float = 0.0  # eps of eq. 8; 0 = the smallest always-safe gap [rad]
    clearance_margin: float = 0.005  # extra robot-robot distance beyond 2 r [m]
    # polygons: every robot centre at least this far from a corner, along the side [m]
    corner_margin: float = 0.03
    starts: int = 1  # number of initial Theta tried (the first is initial_theta) [-]
    # a fixed-contacts plan that is untrackable (predicted RMS > 1 cm, SPEC 9) or whose
    # starts all fail is planned again from this many starts (the first the same), and the
    # one with the lower predicted RMS kept; 0 (or <= starts) = never [-]
    retry_starts: int = 8
    # plans with authority (planning/authority.py): a fixed-contacts plan whose wrench
    # authority (the median over its knots of how far, as a share of its force, the loop
    # can move the knot's wrench in the worst of six directions within the friction
    # cones) is below authority_margin is planned again from its own Theta within cones
    # narrowed to authority_friction x mu, and that plan is kept where, evaluated with the
    # full cones, it is trackable and meets the margin; 0 = never (the paper's program)
    authority_margin: float = 0.05  # [-]
    authority_friction: float = 0.75  # [-] in (0, 1)
    seed: int = 0  # random seed of the multi-start initial Theta [-]
    max_iterations: int = 3000  # solver iteration limit [-]
    tolerance: float = 1e-6  # solver optimality / feasibility tolerance [-]
    initial_theta: list[float] = field(default_factory=list)  # [] = baseline_theta [rad]
    # the in-loop re-plan after a robot loss (planning/replan.py): knots over the rest of
    # the task and the solver's tolerance, coarser than the first plan's to be quick
    replan_knots: int = 20  # [-]
    replan_tolerance: float = 1.0e-4  # [-]
    # contact schedules (SPEC 12): 1 = the paper's fixed contacts; K > 1 = K segments of
    # equal duration, each with its own Theta, solved together; 0 = the smallest K (up to
    # max_segments) whose plan is trackable (predicted RMS <= 1 cm)
    segments: int = 1  # [-]
    max_segments: int = 6  # [-]
    travel_weight: float = 100.0  # cost of the robots' way round between segments [1/m^2]
    # cost of the contacts' motion along the object's boundary (no-slip robots,
    # planning/problem.py): w/2 sum_k sum_i e_ik^2, e_ik the object's velocity at robot
    # i's centre along its contact tangent beyond tan(slide_angle) times its speed along
    # the inward normal; 0 = off (the paper's program) [s^2/m^2]; null = the drive's
    # default (0 holonomic, 1000 differential)
    slide_weight: float | None = None
    slide_angle: float | None = None  # [rad] in [0, pi/2); null = 45 deg


@dataclass
class ControllerConfig:
    """Online control gains (SPEC section 5, paper eq. 10 and 15)."""

    period: float = 0.0078125  # control period, 1/128 s, exact in binary [s]
    log_period: float = 0.03125  # sampling period of the logged time series, 1/32 s [s]
    # Gains of eq. 10 in scale-free terms (drake_push/systems/gains.py): K_P = D Omega,
    # K_D = zeta D, with D the damping the velocity-servoed robot team exerts on the object.
    position_bandwidth: float = 1.0  # omega_p: rate at which a position error decays [1/s]
    orientation_bandwidth: float = 1.0  # omega_theta: the same for the orientation [1/s]
    velocity_feedback: float = 0.0  # zeta: extra damping from the estimated velocity [-]
    # the allocation QP's solver: clarabel | osqp (the MathematicalProgram, each solution
    # refined to the exact optimum) | nnls (the exact active-set method alone, faster)
    allocator_solver: str = "clarabel"
    allocator_regularisation: float = 1e-6  # rho of the allocation QP [-]
    # what the allocation QP's residual is measured in (systems/gains.py,
    # allocation_weight): wrench (the paper's eq. 13: the wrench error itself) | motion
    # (the object's turn a torque residual leaves, at its far end, against the
    # translation a force residual leaves; rescues torque-poor 2-robot grasps) | auto:
    # motion for holonomic robots whose grasp turns the object with friction and whose plan
    # holds the orientation, wrench for torque-rich grasps (a normal force with the longer
    # lever), plans that turn the object and differential robots (docs/closed_loop.md)
    allocator_weight: str = "auto"
    # with noisy poses (pose_noise_* > 0) the motion weight acts on the torque demand
    # low-passed over this, the rest weighed as the paper's QP does; 0 = the raw demand [s]
    allocator_weight_filter: float = 0.5
    preload: float = 0.1  # each robot's minimum normal force, as a share of mu_f m g / n [-]
    min_preload: float = 0.1  # ... and at least this, 5x the 0.02 N "in contact" threshold [N]
    kp_robot: float = 0.5  # K_PR [1/s]; 2 was measured to slide robots along the object (README)
    kv_robot: float = 0.0  # K_VR [m/(N s)]; 0 = 1 / plant.robot_damping (achieved = commanded)
    contact_keeping: float = 50.0  # rate of the robots' contact keeper [1/s]; 0 = off
    # holonomic robots' feed-forward in eq. 15 (twist_feedforward in
    # systems/robot_controller.py): twist (the task's velocity at each contact plus the
    # pose error's correction at the bandwidths above, capped, along the normal in full and
    # along the object in the robot's share of the normal force) | task (the earlier
    # default: the task's velocity alone). Differential robots' law "twist" has its own.
    robot_feedforward: str = "twist"
    # differential robots' contact law (systems/robot_controller.py): twist (the robots head
    # along one commanded twist of the object) | centre | at_b | heading (earlier laws)
    differential_law: str = "twist"
    # law twist's places (systems/robot_controller.py): rolling (each rolls along the
    # object with its robot's heading, s - r gamma constant, SPEC 11.1) | shared (they
    # hold the plan's, following the team's common slide up to 3 cm) | follow (each
    # follows its robot, up to 6 cm); docs/differential_drive.md has all three measured
    differential_places: str = "rolling"
    # holonomic robots' places (systems/robot_controller.py, RobotController._followed):
    # follow (a robot that slid along the object keeps its contact where it is, up to 10
    # cm from the plan's place: its contact frames and the allocator's grasp map follow it,
    # and it is not pulled back) | plan (the plan's places: a robot more than 1 cm off its
    # ray backs out and comes back along it, the earlier law) | auto (follow where the
    # plan is trackable, SPEC 9; the plan's places for contacts that cannot track, which
    # drift further the more their robots slide: docs/closed_loop.md)
    holonomic_places: str = "auto"
    # places "rolling": a rolled place rolls no further from the plan's place than its
    # robot's measured place is, plus this [m] along the object (a robot that slips rather
    # than rolls keeps its place; a place never pulled back); 0 = unbounded
    # (docs/differential_drive.md, "Rolled places bounded by their robots")
    rolling_bound: float = 0.0005
    # law twist: the lean's rate [1/s]; each differential robot at its contact senses its
    # normal force from its drive (motors and tyres) and turns into the object while it
    # presses less than the preload, a keeper for no-slip robots (systems/lean.py); 0 = off
    differential_lean: float = 10.0
    robot_separation: float = 0.003  # robots closer than 2 r + this are pushed apart [m]
    estimator_acceleration_noise: float = 0.05  # Kalman process noise, x and y [m/s^2/sqrt(Hz)]
    estimator_angular_acceleration_noise: float = 0.3  # same for theta [rad/s^2/sqrt(Hz)]
    pose_noise_position: float = 0.0  # std of measured position noise [m]
    pose_noise_orientation: float = 0.0  # std of measured orientation noise [rad]
    pose_delay: float = 0.0  # the pose measurement arrives this late (whole ticks) [s]
    # the estimator predicts the delayed pose to now (pose + pose_delay x velocity)
    pose_delay_compensation: bool = False
    pose_rate: float = 0.0  # pose measurements per second; 0 = one per control tick [Hz]
    approach_standoff: float = 0.15  # robots start this far outside their contacts [m]
    orientation_reference: str = "plan"  # plan (optimiser's theta_o(k)) | task (held, as the paper)
    approach_tolerance: float = 0.005  # robots are "in place" within this distance [m]
    # ... differential robots [m]: 1 mm, so that they touch before they turn to their start
    # heading (turned along the object, a no-slip robot closes a gap only slowly)
    differential_approach_tolerance: float = 0.001
    # robot loss (systems/robot_loss.py): a robot that moves at most a
    # quarter of its command for this long is lost, and the rest re-plan; 0 = no detection
    loss_time: float = 0.25  # [s]
    reposition_standoff: float = 0.03  # re-positioning robots pass this far outside [m]
    reposition_speed: float = 0.08  # ... the one with the longest way at this speed [m/s]


@dataclass
class PlantConfig:
    """The simulation plant (SPEC section 6)."""

    # The defaults are the validated fast settings: one plant step per control tick (a 1 ms
    # step gives the same path within 5 mm, tests/test_diagram.py) and a 2-ring bottom face
    # (the floor friction is within 0.2 % at 1-8 rings, tests/test_plant.py).
    time_step: float = 0.0078125  # MultibodyPlant discrete step, 1/128 s [s]
    contact_model: str = "hydroelastic_with_fallback"  # or hydroelastic | point
    floor_hydroelastic_modulus: float = 1.0e6  # compliant floor modulus [Pa]
    floor_dissipation: float = 5.0  # Hunt-Crossley dissipation [s/m]
    mesh_rings: int = 2  # concentric rings of the object's bottom-face mesh [-]
    robot_damping: float = 50.0  # velocity-servo gain kd of the robot actuators [N s/m]
    robot_effort_limit: float = 20.0  # robot actuator force limit [N]
    robot_mass: float = 0.2  # [kg]
    # differential robots: the wheels' lateral (tyre) stiffness that holds each robot on
    # its no-slip line, a 1 N side push moves it 1 / stiffness sideways [N/m]
    wheel_lateral_stiffness: float = 2000.0
    # differential robots: the wheel motors' velocity-servo gain for turning, as a force
    # gain at each wheel (the heading servo is this x axle^2 / 4) [N s/m]; 0 = robot_damping.
    # 500: a robot pressed against the object turns at its commanded rate (the contact bench)
    wheel_turn_damping: float = 500.0


@dataclass
class FloorPatchesConfig:
    """A non-uniform floor (SPEC section 10): square patches of side ``size`` tiling the
    floor from the world origin, patch ``(i, j)`` covering ``[i size, (i + 1) size) x
    [j size, (j + 1) size)``, each with its own object-floor friction coefficient
    ``mu_f_true (1 + u_ij)``, ``u_ij`` uniform in ``[-spread, spread]``, drawn from
    ``(seed, i, j)`` alone (:func:`drake_push.sim.floor.patch_friction`)."""

    size: float = 0.0  # side of a square patch [m]; 0 = a uniform floor
    spread: float = 0.0  # relative half-range of the patches' coefficients [-], < 1
    seed: int = 0  # seed of the patches' coefficients [-]


@dataclass
class TruthConfig:
    """What the plant really has (SPEC section 10). The optimiser, the wrench law and the
    allocator use the nominal ``object`` and ``friction`` sections; only the plant reads
    this one. ``null`` (the default) = the nominal value, so by default truth = nominal."""

    mass: float | None = None  # true object mass [kg]
    inertia: float | None = (
        None  # true moment of inertia about the vertical through the CoM [kg m^2]
    )
    com_offset: list[float] = field(default_factory=lambda: [0.0, 0.0])  # CoM in B [m]
    object_floor: float | None = None  # true object-floor friction mu_f [-]
    robot_object: float | None = None  # true robot-object friction mu [-]
    floor_patches: FloorPatchesConfig = field(default_factory=FloorPatchesConfig)


@dataclass
class HardwareConfig:
    """The robots and motion capture behind LCM (``drake-push run --hardware``,
    :mod:`drake_push.hardware`): the channels, the watchdog and the wall clock's pace.

    Every tracked body has its own pose channel (``drake_push_lcm.pose2d_t``: the object
    and each robot), every robot its own command channel (``wheel_command_t`` for
    differential robots, ``velocity_command_t`` for holonomic ones), see
    ``drake_push/hardware/lcmtypes/``. Empty channel lists mean the default names
    ``PUSH_ROBOT_<i>_POSE`` and ``PUSH_ROBOT_<i>_COMMAND``, ``i`` from 0.
    """

    lcm_url: str = ""  # "" = LCM's default (LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
    object_channel: str = "PUSH_OBJECT_POSE"  # the object's pose channel
    robot_pose_channels: list[str] = field(default_factory=list)  # one per robot; [] = defaults
    command_channels: list[str] = field(default_factory=list)  # one per robot; [] = defaults
    # the watchdog: a pose stream whose newest valid pose is older than this stops every
    # robot (zero commands) and ends the run [s of the scenario's time]
    max_pose_age: float = 0.1
    startup_timeout: float = 10.0  # every pose stream must deliver within this [s, wall]
    start_tolerance: float = 0.05  # the object must start this near the task's start [m]
    start_orientation_tolerance: float = 0.2  # ... and turned this near it [rad]
    # the wall clock's pace, the same in the controller and the fake hardware: 1 = real
    # time, 0.5 = every second of the scenario takes 2 s [-], in (0, 1]
    rate: float = 1.0
    # the fake hardware (and a robot driver): a robot whose newest command is older than
    # this stops [s of the scenario's time]
    command_timeout: float = 0.1


def robot_pose_channels(s: "Scenario") -> list[str]:
    """The robots' pose channels: ``hardware.robot_pose_channels`` or the defaults."""
    names = s.hardware.robot_pose_channels
    return list(names) if names else [f"PUSH_ROBOT_{i}_POSE" for i in range(s.robots.count)]


def command_channels(s: "Scenario") -> list[str]:
    """The robots' command channels: ``hardware.command_channels`` or the defaults."""
    names = s.hardware.command_channels
    return list(names) if names else [f"PUSH_ROBOT_{i}_COMMAND" for i in range(s.robots.count)]


@dataclass
class Scenario:
    """Everything one run needs."""

    name: str = ""  # short identifier
    description: str = ""  # free text, shown in reports
    object: ObjectConfig = field(default_factory=ObjectConfig)
    robots: RobotsConfig = field(default_factory=RobotsConfig)
    friction: FrictionConfig = field(default_factory=FrictionConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    truth: TruthConfig = field(default_factory=TruthConfig)  # the plant's true parameters
    hardware: HardwareConfig = field(default_factory=HardwareConfig)  # run --hardware (LCM)
    baseline_theta: list[float] = field(default_factory=list)  # non-optimised Theta [rad]
    paper_theta: list[float] = field(default_factory=list)  # the paper's Theta*, for reports [rad]


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``diagrams/``."""
    return sorted(p.stem for p in DIAGRAMS_DIR.glob("*.yaml"))


def resolve_yaml_path(kind: str, directory: Path, name_or_path: str) -> Path:
    """A ``kind`` (scenario, campaign) named by its file stem in ``directory``, or a path
    to a YAML file; raises :class:`ConfigError` naming ``kind`` otherwise."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ConfigError(kind, f"file '{path}' does not exist")
        return path
    candidate = directory / f"{name_or_path}.yaml"
    if not candidate.is_file():
        known = ", ".join(sorted(p.stem for p in directory.glob("*.yaml")))
        raise ConfigError(
            kind,
            f"unknown {kind} '{name_or_path}'; known: {known} (or give a path to a .yaml file)",
        )
    return candidate


def resolve_scenario_path(name_or_path: str) -> Path:
    """A scenario name in ``diagrams/`` or a path to a YAML file."""
    return resolve_yaml_path("scenario", DIAGRAMS_DIR, name_or_path)


def _finite_text(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def _signed(text: str) -> str:
    """``1.0e7`` as YAML 1.1 reads a float: ``1.0e+7`` (and ``1e7`` as ``1.0e+7``)."""
    mantissa, _, exponent = text.lower().partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    if exponent and exponent[0] not in "+-":
        exponent = "+" + exponent
    return f"{mantissa}e{exponent}" if exponent else mantissa


def _check_yaml_types(node, schema, path: str) -> None:
    """Walks raw YAML against the dataclass schema so that unknown keys and wrong types
    are reported with their dotted key (the typed loader's messages do not name it)."""
    if dataclasses.is_dataclass(schema):
        if not isinstance(node, dict):
            raise ConfigError(path or "scenario", f"must be a mapping, got {node!r}")
        hints = typing.get_type_hints(schema)
        for key, value in node.items():
            where = f"{path}.{key}" if path else str(key)
            if key not in hints:
                raise ConfigError(where, f"unknown key; allowed: {', '.join(hints)}")
            _check_yaml_types(value, hints[key], where)
        return
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):  # float | None: null or the type
        if node is None:
            return
        (inner,) = [a for a in typing.get_args(schema) if a is not type(None)]
        _check_yaml_types(node, inner, path)
        return
    if origin is list:
        if not isinstance(node, list):
            raise ConfigError(path, f"must be a list, got {node!r}")
        (item,) = typing.get_args(schema)
        for i, value in enumerate(node):
            _check_yaml_types(value, item, f"{path}[{i}]")
        return
    if schema is bool:
        if not isinstance(node, bool):
            raise ConfigError(path, f"must be true or false, got {node!r}")
    elif schema is float:
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            hint = ""
            if isinstance(node, str) and _finite_text(node):
                # YAML 1.1 (PyYAML, Drake's loader) reads 1.0e7 as text: it wants a sign
                hint = f" (YAML reads an exponent without a sign as text: write {_signed(node)})"
            raise ConfigError(path, f"must be a number, got {node!r}{hint}")
    elif schema is int:
        if isinstance(node, bool) or not isinstance(node, int):
            raise ConfigError(path, f"must be an integer, got {node!r}")
    elif schema is str:
        if not isinstance(node, str):
            raise ConfigError(path, f"must be a string, got {node!r}")


def load_typed(schema, data: str, kind: str):
    """``data`` (YAML text) loaded into the dataclass ``schema`` with ``yaml_load_typed``;
    bad YAML, unknown keys and wrong types raise :class:`ConfigError` naming the key (or
    ``kind`` for the whole document)."""
    try:
        raw = yaml.safe_load(data)
    except yaml.YAMLError as error:
        raise ConfigError(kind, f"is not valid YAML: {error}") from None
    if raw is None:
        raise ConfigError(
            kind, f"is empty: a {kind} file is a mapping of {kind} keys (examples in diagrams/)"
        )
    if not isinstance(raw, dict):
        raise ConfigError(kind, f"must be a mapping of {kind} keys, got {raw!r}")
    _check_yaml_types(raw, schema, "")
    try:
        return yaml_load_typed(schema=schema, data=data)
    except Exception as error:  # anything the walk above did not catch
        raise ConfigError(kind, str(error).strip().splitlines()[0]) from None


def load_scenario(name_or_path: str | None = None, *, data: str | None = None) -> Scenario:
    """Loads and validates a scenario from a name, a path, or a YAML string ``data``."""
    path = None
    if data is None:
        path = resolve_scenario_path(name_or_path)
        data = path.read_text()
    scenario = load_typed(Scenario, data, "scenario")
    if path is not None and not scenario.name:
        scenario.name = path.stem
    validate(scenario)
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The resolved scenario as YAML (``object.inertia: null``, the lamina's, written out:
    ``yaml_dump_typed`` omits a None, which would load back as the default 0.0072). A
    ``hardware`` section at its defaults is left out (it loads back the same), so the
    dump of a simulated scenario, e.g. a campaign's identity, is what it was before the
    section existed."""
    text = yaml_dump_typed(scenario)
    if scenario.hardware == HardwareConfig():  # the top-level block, up to the next key
        lines, kept, inside = text.splitlines(keepends=True), [], False
        for line in lines:
            if not line.startswith((" ", "-")):
                inside = line.startswith("hardware:")
            if not inside:
                kept.append(line)
        text = "".join(kept)
    if scenario.object.inertia is None:
        data = yaml.safe_load(text)
        data.setdefault("object", {})["inertia"] = None
        text = yaml.safe_dump(data, sort_keys=False)
    return text


def replace(scenario: Scenario, **sections) -> Scenario:
    """A copy of ``scenario`` with fields of its sections replaced.

    Example: ``replace(s, optimizer={"knots": 20}, task={"duration": 10.0})``.
    """
    updates = {}
    for section, values in sections.items():
        current = getattr(scenario, section)
        if dataclasses.is_dataclass(current):
            updates[section] = dataclasses.replace(current, **values)
        else:
            updates[section] = values
    result = dataclasses.replace(scenario, **updates)
    validate(result)
    return result


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _positive(name: str, value, unit: str):
    if not (_finite(value) and value > 0):
        raise ConfigError(name, f"must be > 0 {unit}, got {value}")


def _non_negative(name: str, value, unit: str):
    if not (_finite(value) and value >= 0):
        raise ConfigError(name, f"must be >= 0 {unit}, got {value}")


def _choice(name: str, value: str, allowed: tuple[str, ...]):
    if value not in allowed:
        raise ConfigError(name, f"must be one of {', '.join(allowed)}, got '{value}'")


def _theta_list(name: str, values: list[float], count: int):
    if not values:
        return
    if len(values) != count:
        raise ConfigError(name, f"must have robots.count = {count} angles, got {len(values)}")
    if not all(_finite(v) for v in values):
        raise ConfigError(name, f"must be finite angles [rad], got {values}")


def _validate_object(o: ObjectConfig) -> None:
    from drake_push.model.shape_factory import SHAPES, make_shape

    _choice("object.shape", o.shape, SHAPES)
    if o.shape == "ellipse":
        _positive("object.semi_axis_a", o.semi_axis_a, "m")
        _positive("object.semi_axis_b", o.semi_axis_b, "m")
    elif not _finite(o.corner_radius) or o.corner_radius < 0:
        raise ConfigError("object.corner_radius", f"must be >= 0 m, got {o.corner_radius}")
    if o.shape == "rectangle" and (
        len(o.size) != 2 or not all(_finite(v) and v > 0 for v in o.size)
    ):
        raise ConfigError("object.size", f"must be [length, width] > 0 m, got {o.size}")
    if o.shape == "polygon":
        for i, vertex in enumerate(o.vertices):
            if len(vertex) != 2 or not all(_finite(v) for v in vertex):
                raise ConfigError(
                    f"object.vertices[{i}]", f"must be a finite [x, y] in m, got {vertex}"
                )
    make_shape(o)  # convexity, orientation, degeneracy, corner radius (ConfigError)
    _positive("object.height", o.height, "m")
    _positive("object.mass", o.mass, "kg")
    if o.inertia is not None:
        _positive("object.inertia", o.inertia, "kg m^2")


def object_inertia(o: ObjectConfig) -> float:
    """The nominal moment of inertia [kg m^2]: ``object.inertia``, or with null the
    uniform lamina's of the object's shape and mass."""
    if o.inertia is not None:
        return float(o.inertia)
    from drake_push.model.shape_factory import make_shape

    return make_shape(o).lamina_inertia(o.mass)


def validate(s: Scenario) -> None:
    """Range checks; raises :class:`ConfigError` naming the field and its allowed range."""
    o, r, f, t, opt, c, p = (
        s.object,
        s.robots,
        s.friction,
        s.task,
        s.optimizer,
        s.controller,
        s.plant,
    )
    _validate_object(o)
    if not (isinstance(r.count, int) and r.count >= 1):
        raise ConfigError("robots.count", f"must be an integer >= 1, got {r.count}")
    _positive("robots.radius", r.radius, "m")
    _positive("robots.max_speed", r.max_speed, "m/s")
    _positive("robots.max_acceleration", r.max_acceleration, "m/s^2")
    _choice("robots.drive", r.drive, DRIVES)
    _positive("robots.wheel_radius", r.wheel_radius, "m")
    _positive("robots.axle_length", r.axle_length, "m")
    _non_negative("robots.max_wheel_speed", r.max_wheel_speed, "rad/s")
    _positive("robots.control_point", r.control_point, "m")
    if r.control_point > r.radius:
        raise ConfigError(
            "robots.control_point",
            f"must be in (0, robots.radius = {r.radius}] m (a point on the robot), "
            f"got {r.control_point}",
        )
    _non_negative("friction.object_floor", f.object_floor, "")
    _non_negative("friction.robot_object", f.robot_object, "")
    _non_negative("friction.v_eps", f.v_eps, "m/s")
    _choice("friction.gamma", f.gamma, ("paper", "footprint"))
    if f.object_floor == 0:
        raise ConfigError(
            "friction.object_floor", "must be > 0 (the quasi-static model needs floor friction)"
        )

    _choice("task.kind", t.kind, TASK_KINDS)
    _positive("task.duration", t.duration, "s")
    if not (_finite(t.ramp) and 0 <= t.ramp <= t.duration):
        raise ConfigError(
            "task.ramp",
            f"must be in [0, task.duration = {t.duration:g}] s (0 = off: the task as "
            f"written, starting and ending at its own speed), got {t.ramp}",
        )
    if not _finite(t.orientation):
        raise ConfigError("task.orientation", f"must be a finite angle [rad], got {t.orientation}")
    if t.kind in ("bspline", "piecewise_linear"):
        if len(t.points) < 2:
            raise ConfigError(
                "task.points", f"needs at least 2 points for kind '{t.kind}', got {len(t.points)}"
            )
        for i, point in enumerate(t.points):
            if len(point) != 2 or not all(_finite(v) for v in point):
                raise ConfigError(f"task.points[{i}]", f"must be a finite [x, y] in m, got {point}")
        if t.kind == "bspline" and not (2 <= t.order <= len(t.points)):
            raise ConfigError(
                "task.order", f"must be in [2, {len(t.points)}] (number of points), got {t.order}"
            )
    else:
        for name in ("coefficients_x", "coefficients_y"):
            values = getattr(t, name)
            if not values or not all(_finite(v) for v in values):
                raise ConfigError(
                    f"task.{name}", f"must be a non-empty list of finite numbers [m], got {values}"
                )

    if not (isinstance(opt.knots, int) and opt.knots >= 2):
        raise ConfigError("optimizer.knots", f"must be an integer >= 2, got {opt.knots}")
    _positive("optimizer.q_position", opt.q_position, "1/m^2")
    _non_negative("optimizer.q_orientation", opt.q_orientation, "1/rad^2")
    _positive("optimizer.r_effort", opt.r_effort, "1/N^2")
    _non_negative("optimizer.v_ref", opt.v_ref, "m/s")
    _choice("optimizer.solver", opt.solver, SOLVERS)
    _choice("optimizer.gap_constraint", opt.gap_constraint, GAP_CONSTRAINTS)
    _non_negative("optimizer.min_angular_gap", opt.min_angular_gap, "rad")
    _non_negative("optimizer.clearance_margin", opt.clearance_margin, "m")
    _non_negative("optimizer.corner_margin", opt.corner_margin, "m")
    if not (isinstance(opt.starts, int) and opt.starts >= 1):
        raise ConfigError("optimizer.starts", f"must be an integer >= 1, got {opt.starts}")
    if not (isinstance(opt.retry_starts, int) and opt.retry_starts >= 0):
        raise ConfigError(
            "optimizer.retry_starts", f"must be an integer >= 0, got {opt.retry_starts}"
        )
    if not (_finite(opt.authority_margin) and 0 <= opt.authority_margin < 1):
        raise ConfigError(
            "optimizer.authority_margin", f"must be in [0, 1), got {opt.authority_margin}"
        )
    if not (_finite(opt.authority_friction) and 0 < opt.authority_friction < 1):
        raise ConfigError(
            "optimizer.authority_friction", f"must be in (0, 1), got {opt.authority_friction}"
        )
    if not (isinstance(opt.max_iterations, int) and opt.max_iterations >= 1):
        raise ConfigError(
            "optimizer.max_iterations", f"must be an integer >= 1, got {opt.max_iterations}"
        )
    _positive("optimizer.tolerance", opt.tolerance, "")
    _theta_list("optimizer.initial_theta", opt.initial_theta, r.count)
    if not (isinstance(opt.replan_knots, int) and 2 <= opt.replan_knots <= 1000):
        raise ConfigError(
            "optimizer.replan_knots", f"must be an integer in [2, 1000], got {opt.replan_knots}"
        )
    _positive("optimizer.replan_tolerance", opt.replan_tolerance, "")
    if not (isinstance(opt.segments, int) and 0 <= opt.segments <= MAX_SEGMENTS):
        raise ConfigError(
            "optimizer.segments",
            f"must be an integer in [0, {MAX_SEGMENTS}] (0 = automatic, 1 = fixed contacts), "
            f"got {opt.segments}",
        )
    if not (isinstance(opt.max_segments, int) and 1 <= opt.max_segments <= MAX_SEGMENTS):
        raise ConfigError(
            "optimizer.max_segments",
            f"must be an integer in [1, {MAX_SEGMENTS}], got {opt.max_segments}",
        )
    if opt.segments > opt.knots:
        raise ConfigError(
            "optimizer.segments",
            f"must be at most optimizer.knots = {opt.knots}, got {opt.segments}",
        )
    if opt.segments == 0 and opt.max_segments > opt.knots:
        raise ConfigError(
            "optimizer.max_segments",
            f"must be at most optimizer.knots = {opt.knots} (segments: 0), got {opt.max_segments}",
        )
    _non_negative("optimizer.travel_weight", opt.travel_weight, "1/m^2")
    if opt.slide_weight is not None:
        _non_negative("optimizer.slide_weight", opt.slide_weight, "s^2/m^2")
    a = opt.slide_angle
    if a is not None and not (_finite(a) and 0 <= a < math.pi / 2):
        raise ConfigError("optimizer.slide_angle", f"must be in [0, pi/2) rad or null, got {a}")
    _theta_list("baseline_theta", s.baseline_theta, r.count)
    _theta_list("paper_theta", s.paper_theta, r.count)

    _positive("controller.period", c.period, "s")
    _positive("controller.log_period", c.log_period, "s")
    for name in (
        "position_bandwidth",
        "orientation_bandwidth",
        "velocity_feedback",
        "preload",
        "min_preload",
        "kp_robot",
        "kv_robot",
        "estimator_acceleration_noise",
        "estimator_angular_acceleration_noise",
        "pose_noise_position",
        "pose_noise_orientation",
        "approach_standoff",
        "contact_keeping",
        "robot_separation",
        "rolling_bound",
        "differential_lean",
        "loss_time",
    ):
        _non_negative(f"controller.{name}", getattr(c, name), "")
    _positive("controller.approach_tolerance", c.approach_tolerance, "m")
    _positive("controller.reposition_standoff", c.reposition_standoff, "m")
    _positive("controller.reposition_speed", c.reposition_speed, "m/s")
    _positive("controller.allocator_regularisation", c.allocator_regularisation, "")
    _choice("controller.allocator_solver", c.allocator_solver, QP_SOLVERS)
    _choice("controller.robot_feedforward", c.robot_feedforward, ROBOT_FEEDFORWARDS)
    _choice("controller.allocator_weight", c.allocator_weight, ALLOCATOR_WEIGHTS)
    _non_negative("controller.allocator_weight_filter", c.allocator_weight_filter, "s")
    _choice("controller.differential_law", c.differential_law, DIFFERENTIAL_LAWS)
    _choice("controller.differential_places", c.differential_places, DIFFERENTIAL_PLACES)
    _choice("controller.holonomic_places", c.holonomic_places, HOLONOMIC_PLACES)
    _positive("controller.differential_approach_tolerance", c.differential_approach_tolerance, "m")
    _choice("controller.orientation_reference", c.orientation_reference, ("plan", "task"))

    _positive("plant.time_step", p.time_step, "s")
    _choice("plant.contact_model", p.contact_model, CONTACT_MODELS)
    _positive("plant.floor_hydroelastic_modulus", p.floor_hydroelastic_modulus, "Pa")
    _non_negative("plant.floor_dissipation", p.floor_dissipation, "s/m")
    if not (isinstance(p.mesh_rings, int) and 1 <= p.mesh_rings <= 100):
        raise ConfigError("plant.mesh_rings", f"must be an integer in [1, 100], got {p.mesh_rings}")
    _positive("plant.robot_damping", p.robot_damping, "N s/m")
    _positive("plant.robot_effort_limit", p.robot_effort_limit, "N")
    _positive("plant.robot_mass", p.robot_mass, "kg")
    _positive("plant.wheel_lateral_stiffness", p.wheel_lateral_stiffness, "N/m")
    _non_negative("plant.wheel_turn_damping", p.wheel_turn_damping, "N s/m")
    if r.drive == "differential" and p.wheel_lateral_stiffness * p.time_step >= p.robot_damping:
        raise ConfigError(
            "plant.wheel_lateral_stiffness",
            f"must be < plant.robot_damping / plant.time_step = "
            f"{p.robot_damping / p.time_step:g} N/m with differential robots (the joint "
            f"servo's damping is robot_damping - stiffness x time_step), "
            f"got {p.wheel_lateral_stiffness}",
        )
    _validate_truth(s)
    _validate_hardware(s)
    _non_negative("controller.pose_delay", c.pose_delay, "s")
    if c.pose_delay > 10.0:
        raise ConfigError("controller.pose_delay", f"must be in [0, 10] s, got {c.pose_delay}")
    _non_negative("controller.pose_rate", c.pose_rate, "Hz")
    if c.pose_rate > 1.0 / c.period + 1e-9:
        raise ConfigError(
            "controller.pose_rate",
            f"must be in [0, {1.0 / c.period:g}] Hz (one per control tick at most), "
            f"got {c.pose_rate}",
        )


def max_wheel_speed(s: Scenario) -> float:
    """Differential robots' top wheel speed [rad/s]: ``robots.max_wheel_speed``, or the
    one that gives the top speed ``robots.max_speed / robots.wheel_radius`` if 0."""
    r = s.robots
    return r.max_wheel_speed if r.max_wheel_speed > 0 else r.max_speed / r.wheel_radius


def approach_tolerance(s: Scenario) -> float:
    """The distance [m] within which robots are in place at the end of the approach:
    ``controller.approach_tolerance``, or ``controller.differential_approach_tolerance``
    for differential robots."""
    c = s.controller
    if s.robots.drive == "differential":
        return c.differential_approach_tolerance
    return c.approach_tolerance


def contact_preload(s: Scenario) -> float:
    """Each robot's minimum normal force [N] (the allocator's and the plan's bound):
    ``max(controller.preload mu_f m g / n, controller.min_preload)``, nominal values."""
    c = s.controller
    load = s.friction.object_floor * s.object.mass * 9.81
    return max(c.preload * load / s.robots.count, c.min_preload)


@dataclass(frozen=True)
class TrueParameters:
    """The truth section resolved against the nominal values (what the plant simulates)."""

    mass: float  # [kg]
    inertia: float  # [kg m^2]
    com_offset: tuple[float, float]  # CoM in B [m]
    object_floor: float  # [-]
    robot_object: float  # [-]


def true_parameters(s: Scenario) -> TrueParameters:
    """The plant's parameters: ``truth`` where given, the nominal value elsewhere."""
    t = s.truth

    def pick(value, nominal):
        return float(nominal if value is None else value)

    return TrueParameters(
        mass=pick(t.mass, s.object.mass),
        inertia=pick(t.inertia, object_inertia(s.object)),
        com_offset=(float(t.com_offset[0]), float(t.com_offset[1])),
        object_floor=pick(t.object_floor, s.friction.object_floor),
        robot_object=pick(t.robot_object, s.friction.robot_object),
    )


def _validate_truth(s: Scenario) -> None:
    t = s.truth
    for name, unit in (("mass", "kg"), ("inertia", "kg m^2"), ("object_floor", "")):
        if getattr(t, name) is not None:
            _positive(f"truth.{name}", getattr(t, name), unit)
    if t.robot_object is not None:
        _non_negative("truth.robot_object", t.robot_object, "")
    if len(t.com_offset) != 2 or not all(_finite(v) for v in t.com_offset):
        raise ConfigError("truth.com_offset", f"must be a finite [x, y] in m, got {t.com_offset}")
    from drake_push.model.shape_factory import make_shape

    limit = make_shape(s.object).min_radius / 2
    if math.hypot(*t.com_offset) > limit:
        raise ConfigError(
            "truth.com_offset",
            f"must lie within {limit:.3f} m of the centre (half the object's smallest "
            "centre-to-side distance, for an ellipse half the smaller semi-axis), "
            f"got {t.com_offset}",
        )
    p = t.floor_patches
    _non_negative("truth.floor_patches.size", p.size, "m")
    if not (_finite(p.spread) and 0 <= p.spread < 1):
        raise ConfigError("truth.floor_patches.spread", f"must be in [0, 1), got {p.spread}")
    if p.size > 0 and p.size < 0.02:
        raise ConfigError(
            "truth.floor_patches.size", f"must be 0 (uniform) or >= 0.02 m, got {p.size}"
        )


def _validate_hardware(s: Scenario) -> None:
    h, n = s.hardware, s.robots.count
    if not isinstance(h.lcm_url, str) or any(ch.isspace() for ch in h.lcm_url):
        raise ConfigError(
            "hardware.lcm_url", f"must be an LCM URL without spaces, got {h.lcm_url!r}"
        )
    for name in ("robot_pose_channels", "command_channels"):
        given = getattr(h, name)
        if given and len(given) != n:
            raise ConfigError(
                f"hardware.{name}",
                f"must name robots.count = {n} channels (or be [] for the defaults), "
                f"got {len(given)}",
            )
    channels = [h.object_channel, *robot_pose_channels(s), *command_channels(s)]
    for channel in channels:
        if not channel or any(ch.isspace() for ch in channel):
            raise ConfigError(
                "hardware", f"channel names must be non-empty, no spaces: {channel!r}"
            )
    if len(set(channels)) != len(channels):
        raise ConfigError(
            "hardware", f"every pose and command channel must have its own name, got {channels}"
        )
    _positive("hardware.max_pose_age", h.max_pose_age, "s")
    interval = 1.0 / s.controller.pose_rate if s.controller.pose_rate > 0 else 0.0
    least = 2 * s.controller.period + interval + s.controller.pose_delay
    if h.max_pose_age < least:
        raise ConfigError(
            "hardware.max_pose_age",
            f"must be at least two control periods plus the pose interval and delay, "
            f"{least:.4g} s (else fresh poses trip the watchdog), got {h.max_pose_age}",
        )
    _positive("hardware.startup_timeout", h.startup_timeout, "s")
    _positive("hardware.start_tolerance", h.start_tolerance, "m")
    _positive("hardware.start_orientation_tolerance", h.start_orientation_tolerance, "rad")
    if not (_finite(h.rate) and 0 < h.rate <= 1):
        raise ConfigError(
            "hardware.rate", f"must be in (0, 1] (1 = real time, below = slower), got {h.rate}"
        )
    _positive("hardware.command_timeout", h.command_timeout, "s")

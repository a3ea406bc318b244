"""Robot velocity commands (paper eq. 15, SPEC section 5) and the approach phase."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_push.model.dynamics import rotation, wrap_angle
from drake_push.model.shapes import ContactGeometry, Shape, nearest_places
from drake_push.planning.repositioning import RepositioningPath, present_angles
from drake_push.planning.unicycle import UnicycleRepositioning, within_speed
from drake_push.scenario import DIFFERENTIAL_LAWS, DIFFERENTIAL_PLACES, ROBOT_FEEDFORWARDS
from drake_push.systems.differential_drive import (
    TURN_GAIN,
    park_unicycle,
    point_velocity,
    track_unicycle,
)
from drake_push.systems.law_kernels import (
    centre_commands_kernel,
    commanded_twist_kernel,
    heading_servo_kernel,
    keep_kernel,
    place_motion_kernel,
    plan_frames_kernel,
    roll_kernel,
    separate_and_saturate_kernel,
    shared_frames_kernel,
    twist_commands_kernel,
    twist_contact_kernel,
    twist_feedforward_kernel,
)
from drake_push.systems.lean import (
    deflection_update,
    drive_forces,
    lean_speeds,
    lean_velocities,
)

PHASE_APPROACH, PHASE_PUSH, PHASE_REPOSITION = 0.0, 1.0, 2.0  # (systems/supervisor.py)
SEPARATION_GAIN = 10.0  # robots closer than 2 r + separation move apart at this rate [1/s]
RAY_GATE = 0.01  # a pushing robot within this of its normal ray is at its contact [m]
# with noisy poses the gate reads its distance from the ray low-passed over this [s]
GATE_FILTER = 0.2
# ... and a robot at its contact leaves it only past this distance (a hysteresis: the mismatched
# plant slides robots 10-15 mm along the object, and the noise took them in and out of the
# 1 cm gate; paper_polynomial_3_poor_sensing, docs/sensing.md) [m]
RAY_GATE_EXIT = 0.02
# holonomic places "follow": a robot on the ray of a place within this arc of its own is at
# its contact there (docs/closed_loop.md, "Places that follow a slid robot") [m]
FOLLOW_SLIDE_MAX = 0.10
# ... searched for only once a robot is further than this times RAY_GATE from its place [-]
FOLLOW_CHECK = 0.9
FUNNEL = 0.005  # a robot further than this off its ray heads out along the ray first [m]
KEEP_MAX_SPEED = 0.05  # the contact keeper's extra inward speed is at most this [m/s]
LEAN_MAX_SPEED = 0.005  # the lean turns a robot in at most this fast [m/s]
HEADING_TOLERANCE = 0.1  # differential robots start the task turned to within this [rad]
HEADING_BIAS = 0.01  # differential robots' heading leans inwards by this speed [m/s]
STILL_CONTACT_SPEED = 1e-3  # law "twist": a contact slower than this faces its robot [m/s]
REPOSITION_GAIN = 5.0  # re-positioning robots close on their path's point at this rate [1/s]
REPOSITION_TURN_RATE = 2.0  # ... differential ones turn on the spot at this rate [rad/s]
REPOSITION_PEAK_SPEED = 0.75  # ... and their path is never faster than this of max_speed [-]
# law "heading": a robot this far outside its place presses along the normal [m]
CONTACT_SLACK = 0.002
# law "heading": the place error along the object turned into heading [1/s]; 0 = none.
# 0.5 holds the bench's cases better (benchmarks/bench_contact_law.py) but sets the robots
# of a team against each other in the loop (paper_bspline_3 27 cm RMS; docs/differential_drive.md)
HEADING_GAIN = 0.0
# law "twist" (differential robots; docs/differential_drive.md has the measurements):
TWIST_HEADING_GAIN = 20.0  # the heading servo's rate [1/s], in full from ...
TWIST_FADE_SPEED = 0.01  # ... this speed of the robot's place up, in proportion below [m/s]
TWIST_PLACE_GAIN = 0.1  # a robot's place error along the object made good at this rate [1/s]
TWIST_PLACE_TILT = 0.17  # ... by tilting its heading at most this far off its place's motion [rad]
SHARED_SLIDE_MAX = 0.03  # places "shared": a team's common slide is followed up to this [m]
TWIST_SLIDE_MAX = 0.06  # places "follow": a place follows its robot up to this far [m] ...
TWIST_FOLLOW_ANGLE = 1.13  # ... but not where its motion is further than this from the normal
# (65 deg) and further than at the plan's place [rad]
# robot_feedforward "twist" (holonomic robots): the commanded twist's correction is capped
# at this speed [m/s] and rate [rad/s] (twist_feedforward; paper_bspline_3's baseline
# contacts ended 34 cm off uncapped, 7.3 cm capped, 8.3 cm with the task's feed-forward)
TWIST_CORRECTION_SPEED = 0.01
TWIST_CORRECTION_RATE = 0.05
ROLL_SPEED_SHARE = 0.25  # places "rolling": a place rolls at most this share of its speed [-]


def actuator_forces(commands, velocities, damping: float) -> np.ndarray:
    """``f^act_i = k_d (u_i - v_i)``: the force each velocity-servoed robot's actuator
    applies (W) [N], (n, 2), from its own command and velocity (its wheel-motor load:
    proprioception, no pose measurement). Against a still robot body it is the force the
    robot exerts on what it touches (plus ``m_r a_r`` while it accelerates)."""
    return damping * (np.reshape(commands, (-1, 2)) - np.reshape(velocities, (-1, 2)))


def keep_update(keep, pressing, target, *, rate: float, damping: float, dt: float, active):
    """One tick of the contact keeper, a one-sided integral of the normal-force deficit:

        w_i <- clip(w_i + dt rate (f_i^target - f_i^press) / k_d, 0, KEEP_MAX_SPEED)

    and ``w_i = 0`` where ``active`` is false. ``pressing`` are the actuators' forces
    along the inward normals [N], ``target`` the force to keep [N] (the preload). In
    sticking contact ``f^press`` rises by ``k_d dw``, so the deficit decays at ``rate``
    [1/s]; a robot pressing harder keeps ``w = 0`` (no extra squeeze)."""
    w = np.asarray(keep, dtype=float) + dt * rate * (np.asarray(target) - pressing) / damping
    return np.where(active, np.clip(w, 0.0, KEEP_MAX_SPEED), 0.0)


class _Geometry(NamedTuple):
    """The robots against their places on the object (W)."""

    p: np.ndarray  # robot positions (n, 2) [m]
    R_o: np.ndarray  # the object's rotation (2, 2)
    r_W: np.ndarray  # R_o c_i, each place relative to the object (n, 2) [m]
    target: np.ndarray  # p*_i = p_o + R_o c_i (n, 2) [m]
    n_W: np.ndarray  # outward normals (n, 2)
    off_ray: np.ndarray  # distance from the normal ray (cross product with n_i) (n,) [m]
    near: np.ndarray  # off_ray < RAY_GATE: at the contact (n,)
    t_W: np.ndarray  # tangents (CCW) (n, 2)
    shared: np.ndarray | float = 0.0  # law "twist": target less the plan's place (n, 2) [m]


def gate_distances(filtered, off_ray, dt: float, tau: float) -> np.ndarray:
    """One tick of the ray gate's low-pass (first order, time constant ``tau`` [s], step
    ``dt`` [s]): ``filtered + min(1, dt / tau) (off_ray - filtered)`` [m]; a NaN
    ``filtered`` (none yet) starts at ``off_ray``."""
    filtered = np.where(np.isfinite(filtered), filtered, off_ray)
    return filtered + min(1.0, dt / tau) * (np.asarray(off_ray) - filtered)


def gate_contacts(at_contact, filtered) -> np.ndarray:
    """The ray gate with noisy poses, a hysteresis on the low-passed distance ``filtered``
    from each robot's ray [m] (:func:`gate_distances`): a robot that was at its contact
    (``at_contact``) stays there while ``filtered < RAY_GATE_EXIT``, one that was not gets
    there once ``filtered < RAY_GATE``."""
    filtered = np.asarray(filtered)
    return np.where(at_contact, filtered < RAY_GATE_EXIT, filtered < RAY_GATE)


def desired_headings(contact_velocities, n_W, twist: bool = False) -> np.ndarray:
    """Differential robots' heading at their contacts (W) [rad], (n,), for contact
    velocities ``v_ci`` (W) and outward normals ``n_W`` (W).

    - The earlier laws: along ``v_ci`` plus ``HEADING_BIAS`` along the inward normal
      ``-n_i``, so a robot moves with its contact and faces the object where the contact
      is slow.
    - ``twist`` (law "twist"): the heading its :func:`heading_servo` holds, along ``v_ci``
      or, where that points away from the object, along ``-v_ci`` (it drives backwards);
      along the inward normal where the contact stands still (below 1 mm/s). A robot
      that starts at the lean's heading instead must turn at the task's start, by
      10-30 deg at the random tasks' speeds, and that turn moved robots off their
      contacts for seconds (docs/differential_drive.md)."""
    v = np.asarray(contact_velocities, dtype=float)
    inward = -np.asarray(n_W, dtype=float)
    if not twist:
        lean = v + HEADING_BIAS * inward
        return np.arctan2(lean[:, 1], lean[:, 0])
    towards = np.where(np.sum(v * inward, axis=1, keepdims=True) >= 0.0, v, -v)
    still = np.hypot(v[:, 0], v[:, 1]) < STILL_CONTACT_SPEED
    d = np.where(still[:, None], inward, towards)
    return np.arctan2(d[:, 1], d[:, 0])


def contact_velocities(velocity, r_W) -> np.ndarray:
    """``v_ci = v + omega x r_i`` (W) [m/s], (n, 2): the velocities of the points ``r_W``
    (relative to the object's origin, W) when the object moves at ``[v_x, v_y, omega]``."""
    v = np.asarray(velocity, dtype=float)
    return v[:2] + v[2] * np.stack([-r_W[:, 1], r_W[:, 0]], axis=1)


def twist_feedforward(
    task_velocity,
    twist,
    r_W,
    n_W,
    t_W,
    normal_forces,
    max_speed: float = TWIST_CORRECTION_SPEED,
    max_rate: float = TWIST_CORRECTION_RATE,
) -> np.ndarray:
    """Holonomic robots' contact velocities (W) [m/s], (n, 2), with ``robot_feedforward:
    twist``: the task's velocity at each place plus the correction ``dV = V - v_d`` of
    the commanded twist ``V`` (:func:`commanded_twist`) there,

        v_ci = v_d(r_i) + (n_i . dV(r_i)) n_i + s_i (t_i . dV(r_i)) t_i,
        s_i = f_ni / max_j f_nj,

    along its normal ``n_i`` in full and along its tangent ``t_i`` in proportion to the
    normal force ``f_ni`` it is allocated (``normal_forces`` [N], (n,); s = 0 where none
    is). A robot makes its contact move with it along the object only by friction, up to
    ``mu f_n``: the most loaded robot drags the object with the correction, while one at
    the preload would only slide off its place. ``dV``'s linear part is capped at
    ``max_speed`` [m/s] (its direction kept) and its rate at ``max_rate`` [rad/s]: a
    larger correction is one the grasp could not make (docs/closed_loop.md has the
    measurements). Compiled: :func:`~drake_push.systems.law_kernels.twist_feedforward_kernel`
    (:func:`~drake_push.systems.law_kernels.twist_feedforward_reference` is the numpy
    the tests hold it to)."""
    return twist_feedforward_kernel(
        *_floats(task_velocity, twist, r_W, n_W, t_W, normal_forces),
        float(max_speed),
        float(max_rate),
    )


def motion_angles(velocity, R_o, p_BR, t_B, z_B) -> np.ndarray:
    """``|gamma*|`` (n,) [rad]: the angle from each inward normal ``z_B`` (B) of the
    velocity of the object's point ``p_BR`` (B), the object turned by ``R_o`` and moving
    at ``velocity`` (W) [m/s, m/s, rad/s]; ``t_B`` the tangents (SPEC 11.1)."""
    v = contact_velocities(velocity, np.asarray(p_BR) @ R_o.T) @ R_o  # in B
    return np.abs(np.arctan2(np.sum(v * t_B, axis=1), np.sum(v * z_B, axis=1)))


def roll_update(angles, previous, directions, shape: Shape, radius: float, max_turn=np.inf):
    """One tick of the places "rolling" (SPEC 11.1: without slip at the contact a robot
    rolls, its place ``s`` along the boundary and its heading's angle ``gamma`` from the
    inward normal keeping ``s - r gamma`` constant): ``(angles', previous')`` (n,) each
    [rad], the places on ``shape`` rolled from ``angles`` by their robots' turn since the
    last tick, and the direction they have rolled to.

    ``directions`` and ``previous`` are the directions [rad] the robots head along (or
    against: a robot that drives backwards), relative to the object, now and as far as
    the places have rolled; NaN in either: no roll. With ``gamma = psi - alpha(s)``
    (``alpha`` the normal's direction, ``d alpha = kappa ds``) rolling gives ``ds = r dpsi
    / (1 + kappa r)``, i.e. ``dtheta = r dpsi / |dp_BR/dtheta|`` along the robots' centre
    curve: along a face the place rolls, round a sharp corner the robot pivots about the
    vertex (``gamma`` stays). ``dpsi`` is taken modulo pi (a reversal is no turn) and at
    most ``max_turn`` [rad] (n,) per tick; the rest rolls on later ticks
    (:func:`~drake_push.systems.law_kernels.roll_kernel`)."""
    angles = np.asarray(angles, dtype=float)
    n = angles.shape[0]
    dp = shape.contact(angles, radius).dp_BR
    speed = np.sqrt(dp[:, 0] * dp[:, 0] + dp[:, 1] * dp[:, 1])  # > 0 (a corner: r)
    previous, directions, max_turn = (_vector(x, n) for x in (previous, directions, max_turn))
    return roll_kernel(angles, previous, directions, speed, float(radius), max_turn)


def bound_by_robots(rolled, before, measured, plan, arc_speed, bound: float) -> np.ndarray:
    """Rolled places (n,) [rad] that roll no further from the plan's places ``plan`` than
    their robots' measured places ``measured`` are, plus ``bound`` [m] of arc length
    (``arc_speed`` the curve's ``|dp_BR/dtheta|`` near them [m/rad], to first order);
    ``before`` are the places before this tick's roll, and a place already further out
    than that stays where it was (the bound limits a roll, it never pulls a place back).

    Rolling assumes the contact does not slip; a robot whose heading turns faster than
    its friction lets it roll slips instead and stays where it is, and its rolled place
    would run away from it (the bench's spins and sweeps: 5-79 mm), the law chasing it.
    Bounded, the place goes no further than the robot went; where the robot rolls, it
    goes with it. Never pulling back keeps pose noise from ratcheting the place to the
    plan's (the measured place moves by the noise; a symmetric hold about it did worse
    against a mismatched plant: docs/differential_drive.md)."""
    width = bound / np.maximum(np.asarray(arc_speed, dtype=float), 1e-9)
    plan, measured, before = (np.asarray(x, dtype=float) for x in (plan, measured, before))
    lo = np.minimum(np.minimum(plan, measured) - width, before)
    hi = np.maximum(np.maximum(plan, measured) + width, before)
    return np.clip(np.asarray(rolled, dtype=float), lo, hi)


def _vector(x, n: int) -> np.ndarray:
    """``x`` as a float array of shape (n,) (a scalar repeated)."""
    x = np.asarray(x, dtype=float)
    return x if x.shape == (n,) else np.full(n, x)


def place_directions(velocity, task_velocity, pose, p_BR) -> np.ndarray:
    """The directions (B) [rad], (n,), of the object's motion at the robots' places
    ``p_BR`` (B), the object at ``pose`` (W) moving at ``velocity`` (W) [m/s, m/s, rad/s]
    (law twist's commanded twist: the headings the robots servo to); NaN where the task
    itself (``task_velocity``, W) moves the place slower than ``TWIST_FADE_SPEED`` (the
    task's start and end, a stop: there the commanded twist is the pose error's alone,
    and its direction no heading to roll with)
    (:func:`~drake_push.systems.law_kernels.place_motion_kernel`)."""
    return place_motion_kernel(*_floats(velocity, task_velocity, pose, p_BR), TWIST_FADE_SPEED)[0]


def _floats(*arrays):
    return tuple(np.asarray(a, dtype=float) for a in arrays)


def start_headings(pose, p_BR, n_B, start_velocity, twist: bool = False) -> np.ndarray:
    """The headings (W) [rad], (n,) differential robots turn to before the task starts:
    :func:`desired_headings` (``twist``: law "twist"'s) of the velocities their places
    ``p_BR`` (B) will have when the object at ``pose`` moves at ``start_velocity`` (W),
    outward normals ``n_B``."""
    R_o = rotation(pose[2])
    v_c = contact_velocities(start_velocity, np.asarray(p_BR) @ R_o.T)
    return desired_headings(v_c, np.asarray(n_B) @ R_o.T, twist)


def commanded_twist(velocity, desired_pose, pose, gains) -> np.ndarray:
    """Law "twist": the one twist every robot of the team follows (W) [m/s, m/s, rad/s],

        V = v_d + diag(omega_p, omega_p, omega_theta) (x_d - x_o),

    the task's velocity plus the pose error (the angle wrapped) made good at the wrench
    law's bandwidths ``gains`` = ``(omega_p, omega_p, omega_theta)`` [1/s]. With every
    robot's heading along V at its centre, the no-slip robots agree on one motion of the
    object (a jammed robot fixes the velocity of the object's point under it across its
    heading; robots headed for different motions would fight through their tyres).
    Compiled: :func:`~drake_push.systems.law_kernels.commanded_twist_kernel`
    (:func:`~drake_push.systems.law_kernels.commanded_twist_reference` is the numpy)."""
    return commanded_twist_kernel(*_floats(velocity, desired_pose, pose, gains))


def heading_servo(h, v_c, omega_o: float, d: float) -> np.ndarray:
    """Law "twist": the command of the linearised point ``B = p + d h`` (W) [m/s], (n, 2),
    that moves a robot headed along ``h`` (n, 2) at ``v = h . v_c`` and turns it at

        omega = omega_o + TWIST_HEADING_GAIN min(1, |v_c| / TWIST_FADE_SPEED) delta,

    ``delta`` the angle from ``h`` to ``v_c`` (n, 2), its place's velocity, or to ``-v_c``
    where ``h . v_c < 0`` (it drives backwards: never a turn of more than 90 deg), and
    ``omega_o`` the object's turn rate [rad/s]. Feedback linearisation (``v = h . u``,
    ``omega = h_perp . u / d``) turns it back into exactly these
    (:func:`~drake_push.systems.law_kernels.heading_servo_kernel`)."""
    h, v_c = _floats(h, v_c)
    return heading_servo_kernel(
        h, v_c, float(omega_o), float(d), TWIST_HEADING_GAIN, TWIST_FADE_SPEED
    )


def contact_targets(pose: np.ndarray, p_BR: np.ndarray) -> np.ndarray:
    """``p*_i = p_o + R_o c_i``: where each robot's centre should be (W) [m], (n, 2)."""
    return pose[:2] + p_BR @ rotation(pose[2]).T


class RobotController(LeafSystem):
    """Velocity commands of the robots, sampled every ``period`` seconds.

    .. pydrake_system::

        name: RobotController
        input_ports:
        - robot_positions
        - estimated_pose
        - robot_velocities
        - desired_velocity
        - contact_forces
        - phase
        - contact_angles
        - working_robots
        - robot_headings
        - desired_pose
        output_ports:
        - velocity_commands
        - desired_headings
        - expected_velocities
        - places_in_use

    Pushing (``phase`` = 1), paper eq. 15 plus the contact point's velocity:

        u_i = v_ci + K_PR (p*_i - p_i) + K_VR R_o R_ci f_ci,

    where ``p*_i = p_o + R_o c_i`` is the robot centre's place on the object, ``v_ci`` the
    *desired* velocity of that point (``v_d + omega_d x R_o c_i``, from the task; with
    ``feedforward="twist"``, the default of ``controller.robot_feedforward``, plus the
    correction of the commanded twist, :func:`twist_feedforward`) and ``f_ci`` the
    allocated force in C_i. The ``v_ci`` term is not in the paper: a
    velocity-servoed robot (the plant's actuators apply ``k_d (u - v)``) otherwise needs a
    position lag ``|v_o| / K_PR`` behind the object to keep up, i.e. it loses contact.
    With it, a robot in contact moving with the object presses with about
    ``k_d K_VR |f_ci|``: ``K_VR = 1 / k_d`` makes the achieved contact force equal the
    commanded one. In contact (within 1 cm of its normal ray) the position term's
    outward part is dropped: it would otherwise back the robot out wherever the real
    surface lies inside the nominal one (the mesh's facets: 1 mm near the ends of the
    0.5 x 0.2 m ellipse, enough to cancel a 0.1 N preload). (Feeding forward the *estimated* object
    velocity instead closes a positive loop robot -> object -> estimate -> robot, and
    rectifies the estimate's noise: docs/closed_loop.md.)

    With noisy poses (``gate_filter`` > 0) the 1 cm gate is on each robot's distance
    from its ray low-passed over ``gate_filter`` seconds (:func:`gate_distances`): the
    estimate's noise at a place far from the centre (0.02 rad is 1 cm at 0.5 m) would
    otherwise take a robot at its contact for one off it, and the position term would
    back it out, tick after tick; a robot that has really slid off its place still leaves
    the gate within a fraction of a second. With the filter the gate has a hysteresis
    (:func:`gate_contacts`): a robot at its contact leaves it only once that distance
    passes ``RAY_GATE_EXIT`` (2 cm), since a mismatched plant slides robots 10-15 mm along
    the object and the noise then took them in and out of the 1 cm gate.

    Contact that holds (the *contact keeper*, ``keep_rate`` > 0): each robot knows the
    force its own actuator applies, ``f^act_i = k_d (u_i - v_i)`` from its command and
    its velocity (proprioception: the wheel motors' load, no pose measurement). A pushing
    robot within 1 cm of its ray whose actuator presses less than ``keep_force`` (the
    allocator's preload) along its inward normal ``z_i`` adds an inward speed ``w_i``:

        w_i <- clip(w_i + dt keep_rate (keep_force - f^act_i . z_i) / k_d, 0, 5 cm/s),
        u_i <- u_i + w_i z_i,

    a one-sided integral of the force deficit (:func:`keep_update`). A robot the object
    outruns, or that a gap has opened in front of, speeds up until it presses with the
    preload again; a robot that presses at least that much keeps ``w_i = 0``, so the
    keeper adds no squeeze and leaves the servo damping of the pushing robots alone.
    Keeping the whole allocated force instead (``keep_force`` = f_ci) was measured to
    turn the 2-robot paper scenarios off course (docs/closed_loop.md).

    Robots never touch (``separation`` > 0): two robots whose centres are closer than
    ``2 r + separation`` get velocities ``10 (2 r + separation - d) / s`` apart along the
    line between them.

    Approach (``phase`` = 0): ``u_i = K_PR (target_i - p_i)`` with the target on the
    outward normal ray through the contact point, ``target_i = p*_i + s_i n_i``, where
    ``s_i = clip(2 (d_i - 5 mm), 0, standoff)`` and ``d_i`` is the robot's distance from
    that ray. A robot on its ray drives straight in; one off its ray first heads for a
    point outside the object on the ray, so it does not cut through the convex object
    and, the rays of a convex shape diverging outwards, does not cross a neighbour's
    path. Robots start on their rays (``standoff`` out). The same funnel brings a robot
    that was knocked off its contact back during pushing.

    ``expected_velocities`` are the commands less the part of them that presses,
    ``K_VR R_o R_ci f_ci - w_i n_i`` (scaled by the same saturation): the velocity a
    working robot in sticking contact moves at when it presses as commanded (the loss
    detector compares it with the robot's odometry, :mod:`drake_push.systems.robot_loss`).

    Every ``|u_i|`` is saturated at ``max_speed``. Positions and commands are in W [m,
    m/s]; ``velocity_commands`` is the state the last tick stored (a state output port).

    Differential robots (``headings``): in contact the position term keeps only its
    normal part. A differential robot can correct a lag along the object only by
    turning, which tilts its motors' force off the normal and out of the friction cone
    (measured: docs/differential_drive.md). ``law`` (``controller.differential_law``)
    chooses where their command is evaluated (SPEC 11.1; measured on the one-robot bench,
    :mod:`drake_push.sim.contact_bench`, ``benchmarks/bench_contact_law.py``):

    - ``twist`` (the default): the heading law below, with the object's velocity taken
      from one commanded twist of the whole team, :func:`commanded_twist` (the task's
      velocity plus the pose error from the ``desired_pose`` input), a heading servo
      (:func:`heading_servo`: along the place's velocity ``v_c`` or, where that is the
      shorter turn, against it, driving backwards), pressing with ``K_VR (f_ci . h)``
      (the allocated force's part along the heading), the robot's own place error made
      good by tilting the heading (``TWIST_PLACE_GAIN``, at most ``TWIST_PLACE_TILT``),
      and the places (``places``):

      - ``"shared"`` (this class's default): the plan's places, following the team's shared
        slide along the object (:func:`~drake_push.systems.law_kernels.shared_slide`, up
        to ``SHARED_SLIDE_MAX``) so that only each robot's own part of its place error
        counts against its ray gate;
      - ``"rolling"`` (``controller.differential_places``'s default, which needs
        ``object_shape``): each place rolls along the object with its robot's heading (SPEC
        11.1: without slip at the contact ``s - r gamma`` stays constant;
        :func:`roll_update` along the :func:`place_directions` of the commanded twist,
        at most ``ROLL_SPEED_SHARE`` of the task's speed at the place), so that a robot
        whose heading the task turns keeps its contact where rolling takes it instead
        of slipping back to the plan's place; the contact frames (normal, tangent, the
        allocated force's directions) are the rolled place's; then the shared slide on
        top;
      - ``"follow"``: each place following its robot along the object
        (``object_shape``: the nearest point of the robot centres' curve, at most
        ``TWIST_SLIDE_MAX`` from the plan's, :func:`~drake_push.model.shapes.nearest_places`),
        so that a robot the object has slid along keeps its contact, its gap and its
        normal measured where it is, while the tilt above brings it back to the plan's
        place; but a place does not follow into where its motion is further than
        ``TWIST_FOLLOW_ANGLE`` from its normal and further than at the plan's place
        (:func:`motion_angles`): there the robot keeps the plan's place, and leaving its
        ray, is taken back to it;

      and, with ``lean`` (its rate > 0), the lean (:mod:`~drake_push.systems.lean`): each
      robot at its contact reads its normal force from its drive (the motors' load from
      its command and odometry, the tyres' deflection integrated from its sideways speed)
      and, while that is below ``keep_force``, turns into the object (the place's velocity
      gains ``w (h_perp . z) h_perp``); the contact keeper above is then off;
    - ``centre``: ``u_i`` as above, for the robot's centre, applied to the
      linearised point ``B = p + d h`` (``d = control_point``, ``h`` the heading from the
      ``robot_headings`` input);
    - ``at_b``: the same, with the object's velocity taken at ``B``,
      ``V(B) = v_d + omega_d x (B - p_o)``, so that a robot whose heading is parallel to
      the object's velocity at its centre turns with the object (SPEC 11.1, candidate B);
    - ``heading``: in contact, ``u_i = V(B) + HEADING_GAIN e_t (t_i . h_perp) h_perp +
      P_i h`` with the pressing speed along the heading (:meth:`_heading_law`), so the
      heading follows the object's velocity at the centre (corrected by the place error
      ``e_t`` along the tangent, if ``HEADING_GAIN`` > 0) and pressing changes only the
      forward speed.

    ``desired_headings`` [rad] are for differential robots
    (:class:`~drake_push.systems.differential_drive.FeedbackLinearization`, which turns a
    robot on the spot towards a finite one): during the approach, for a robot within
    ``place_tolerance`` of its place, the heading along the velocity its contact point
    will have at the task's start (``start_velocity``, the task's ``[v_x, v_y, omega]``
    at 0), leaning inwards (:func:`desired_headings`): each robot starts the task turned
    the way it will move. NaN otherwise (no turn asked). The supervisor starts the task
    on the same tick as this law's update, so for one tick (1/128 s) after the start the
    robots still turn on the spot.

    Robot loss and contact schedules (``shape`` given): the contacts in use come from
    the ``contact_angles`` and ``working_robots`` inputs (the supervisor's; NaN and 0
    for a lost robot, which is then commanded 0). When the supervisor switches to
    re-position (phase 2), at a schedule's switch or after a re-plan, the working
    robots follow
    :class:`~drake_push.planning.repositioning.RepositioningPath` from the angles in
    use to the new ones (``reposition = (standoff, speed)``), around the resting object
    (at its estimated pose): ``u_i = v_path + REPOSITION_GAIN (p_path - p_i)``, with the
    separation term and the saturation above; the allocated forces are ignored. New
    contacts mid-way (a robot lost on its way) start a new move from the angles the
    robots have reached. Differential robots cannot follow the path's corners: they
    follow its turn-move-turn plan
    (:class:`~drake_push.planning.unicycle.UnicycleRepositioning`: turn on the spot,
    back off along the normal, turn, around, turn, in facing the new contact) from the
    angles they are at (:func:`~drake_push.planning.repositioning.present_angles`: their
    places slide), tracked by Kanayama's law; at its end each finishes as the approach
    does, turning at its place to :func:`desired_headings` of
    the task's velocity at the paused clock (``desired_velocity``).

    The contact keeper's force ``k_d (u_i - v_i)`` is a holonomic robot's. For a
    differential robot ``u_i`` drives the point ``d`` ahead of the axle while ``v_i`` is
    the centre's: while it turns at ``omega`` the estimate is off by ``k_d d omega``
    (0.25 N at 0.5 rad/s, d = 10 mm), and the tyres' share of the contact force is not
    seen at all. Reading only the motors' force along the heading was measured to do
    worse (docs/differential_drive.md).
    """

    # True: the per-tick steps compiled in law_kernels run as their numpy references (tests)
    numpy_reference = False

    def __init__(
        self,
        contacts: ContactGeometry,
        *,
        period: float,
        kp: float,
        kv: float,
        max_speed: float,
        standoff: float,
        keep_rate: float = 0.0,
        keep_force: float = 0.0,
        separation: float = 0.0,
        radius: float = 0.05,
        start_velocity=(0.0, 0.0, 0.0),
        headings: bool = False,
        place_tolerance: float = 0.005,
        shape: Shape | None = None,
        reposition: tuple[float, float] = (0.03, 0.08),
        law: str = "centre",
        twist_gains=(1.0, 1.0),
        feedforward: str = "task",
        control_point: float = 0.0,
        friction: float = 0.2,
        object_shape: Shape | None = None,
        places: str = "shared",
        roll_bound: float = 0.0,
        gate_filter: float = 0.0,
        lean: tuple[float, float] = (0.0, 0.0),
        follow: bool = False,
    ):
        """``contacts`` at Theta*; ``kp`` = K_PR [1/s], ``kv`` = K_VR = 1 / k_d [m/(N s)],
        ``max_speed`` [m/s], ``standoff`` [m], ``keep_rate`` [1/s], ``keep_force`` [N],
        ``separation`` [m], ``radius`` (the robots') [m] and ``start_velocity`` (the
        task's at 0, W) [m/s, rad/s]; ``headings``: differential robots (compute
        ``desired_headings`` for robots within ``place_tolerance`` [m] of their places,
        NaN otherwise; no tangential position term in contact); ``shape`` (the
        object's): follow the supervisor's contacts and re-position after a robot loss,
        along paths ``reposition = (standoff [m], speed [m/s])``; ``twist_gains`` =
        ``(omega_p, omega_theta)`` [1/s] of :func:`commanded_twist` (law "twist", and
        law "centre" with ``feedforward`` "twist": :func:`twist_feedforward`; "task":
        the task's velocity alone),
        ``control_point`` d [m] and ``friction`` mu (laws "heading" and "twist");
        ``places`` (law "twist"): "shared" or "follow", each place following its robot
        along ``object_shape`` (:func:`~drake_push.model.shapes.nearest_places`), or
        "rolling", bounded by its robot with ``roll_bound`` [m] if that is > 0
        (:func:`bound_by_robots`);
        ``gate_filter`` [s]: the ray gate's low-pass (0: none); ``lean`` = ``(rate [1/s],
        k_lat [N/m])`` (law "twist"): the lean's rate (0: off) and the tyres' lateral
        stiffness it assumes (:mod:`~drake_push.systems.lean`); ``follow`` (holonomic
        robots, law "centre", needs ``object_shape``): the places follow robots that slid
        along the object (:meth:`_followed`). See the class docstring."""
        super().__init__()
        self._shape, self._reposition = shape, reposition
        if places not in DIFFERENTIAL_PLACES:
            raise ValueError(f"places must be one of {DIFFERENTIAL_PLACES}, got {places!r}")
        if places in ("follow", "rolling") and law == "twist" and object_shape is None:
            raise ValueError(f"places {places!r} needs the object_shape")
        self._object_shape, self._places = object_shape, places
        self._roll_bound = float(roll_bound)
        self._gate_filter = gate_filter
        self._follow = bool(follow)
        if self._follow and (headings or law != "centre" or object_shape is None):
            raise ValueError("follow needs holonomic robots (law 'centre') and object_shape")
        self._lean_rate, self._lean_stiffness = (float(x) for x in lean)
        if self._lean_rate > 0 and not (law == "twist" and headings and self._lean_stiffness > 0):
            raise ValueError("lean needs law 'twist', differential robots and k_lat > 0")
        self._theta = np.asarray(contacts.theta, dtype=float)  # the places' angles in use
        self._contacts_key = np.asarray(contacts.theta, dtype=float).tobytes()
        self._path_memo = (None, None)
        self._unicycle_memo = (None, None)
        self._p_BR = np.asarray(contacts.p_BR)
        self._t_B = np.asarray(contacts.t)  # R_BC = [t z], z = -n
        self._n_B = np.asarray(contacts.n)
        self._n = len(self._p_BR)
        self._kp, self._kv, self._vmax, self._standoff = kp, kv, max_speed, standoff
        self._separation, self._radius = separation, radius
        self._keep_rate, self._keep_force, self._period = keep_rate, keep_force, period
        self._start_velocity = np.asarray(start_velocity, dtype=float)
        self._headings, self._place_tolerance = headings, place_tolerance
        if law not in DIFFERENTIAL_LAWS:
            raise ValueError(f"law must be one of {DIFFERENTIAL_LAWS}, got {law!r}")
        self._law, self._d, self._mu = law, control_point, friction
        self._twist_gains = np.array([twist_gains[0], twist_gains[0], twist_gains[1]], float)
        if feedforward not in ROBOT_FEEDFORWARDS:
            raise ValueError(
                f"feedforward must be one of {ROBOT_FEEDFORWARDS}, got {feedforward!r}"
            )
        # eq. 15's contact velocities from the commanded twist (twist_feedforward)
        self._twist_feedforward = feedforward == "twist" and law == "centre"
        n = self._n
        self._positions = self.DeclareVectorInputPort("robot_positions", 2 * n)
        self._robot_velocities = self.DeclareVectorInputPort("robot_velocities", 2 * n)
        self._pose = self.DeclareVectorInputPort("estimated_pose", 3)
        self._velocity = self.DeclareVectorInputPort("desired_velocity", 3)
        self._forces = self.DeclareVectorInputPort("contact_forces", 2 * n)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._angles = self.DeclareVectorInputPort("contact_angles", n)
        self._working = self.DeclareVectorInputPort("working_robots", n)
        # differential robots' headings [rad] (read by the laws "at_b" and "heading")
        self._robot_headings = self.DeclareVectorInputPort("robot_headings", n)
        # the task's pose (W) [m, m, rad] (read by the law "twist")
        self._desired_pose = self.DeclareVectorInputPort("desired_pose", 3)
        self._u_state = self.DeclareDiscreteState(2 * n)  # the commands u
        self._expected_state = self.DeclareDiscreteState(2 * n)  # u less its pressing part
        # [start time of the move (NaN: none), the angles it goes from (n) and to (n), the
        # differential robots' headings then (n, B; NaN otherwise)]
        self._move_state = self.DeclareDiscreteState(np.full(3 * n + 1, np.nan))
        self._in_use_state = self.DeclareDiscreteState(np.asarray(contacts.theta, dtype=float))
        self._keep_state = self.DeclareDiscreteState(n)  # the keeper's speeds w
        # the lean: the tyres' sideways deflections from the no-slip lines, integrated [m]
        self._deflection_state = self.DeclareDiscreteState(n)
        self._lean_state = self.DeclareDiscreteState(n)  # ... and its integral part [m/s]
        self._force_state = self.DeclareDiscreteState(n)  # ... and the normal forces sensed [N]
        self._heading_state = self.DeclareDiscreteState(np.full(n, np.nan))  # [rad]
        # gate_filter > 0: each robot's low-passed distance from its ray (NaN: restart) [m]
        self._gate_state = self.DeclareDiscreteState(np.full(n, np.nan))
        # ... and whether each robot was at its contact on the last tick (gate_contacts) [0/1]
        self._at_contact_state = self.DeclareDiscreteState(np.zeros(n))
        # places "rolling": [the plan's angles they roll from (n), the rolled angles (n),
        # the directions the robots headed along relative to the object, as of the last
        # tick that had one (n, NaN: none)] [rad] (roll_update, place_directions)
        self._roll_state = self.DeclareDiscreteState(self._unrolled())
        # the places' angles in use [rad] (n, NaN: a lost robot): the rolled ones while
        # pushing with places "rolling", the contacts in use otherwise
        self._places_state = self.DeclareDiscreteState(self._theta.copy())
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._commands_output = self.DeclareStateOutputPort("velocity_commands", self._u_state)
        self._expected_output = self.DeclareStateOutputPort(
            "expected_velocities", self._expected_state
        )
        self._headings_output = self.DeclareStateOutputPort("desired_headings", self._heading_state)
        self._places_output = self.DeclareStateOutputPort("places_in_use", self._places_state)

    def get_robot_positions_input_port(self):
        return self._positions

    def get_robot_velocities_input_port(self):
        return self._robot_velocities

    def get_estimated_pose_input_port(self):
        return self._pose

    def get_desired_velocity_input_port(self):
        return self._velocity

    def get_contact_forces_input_port(self):
        return self._forces

    def get_phase_input_port(self):
        return self._phase

    def get_contact_angles_input_port(self):
        return self._angles

    def get_working_robots_input_port(self):
        return self._working

    def get_robot_headings_input_port(self):
        return self._robot_headings

    def get_desired_pose_input_port(self):
        return self._desired_pose

    def get_velocity_commands_output_port(self):
        return self._commands_output

    def get_expected_velocities_output_port(self):
        return self._expected_output

    def get_desired_headings_output_port(self):
        return self._headings_output

    def get_places_in_use_output_port(self):
        return self._places_output

    def _geometry(
        self, positions, pose, pushing: bool = False, velocity=None, rolled=None
    ) -> _Geometry:
        """Where the robots are against their places on the object (one pass per tick);
        ``rolled`` (places "rolling"): the places' angles [rad], in use instead of the plan's."""
        p = np.reshape(positions, (self._n, 2))
        R_o = rotation(pose[2])
        p_BR, n_B, t_B = self._p_BR, self._n_B, self._t_B
        if pushing and rolled is not None:
            geo = self._object_shape.contact(rolled, self._radius)
            p_BR, n_B, t_B = geo.p_BR, geo.n, geo.t
        if pushing and self._law == "twist" and self._places in ("shared", "rolling"):
            # the team's shared slide along the object: the places follow it, and only each
            # robot's own part of its place error counts against its ray (shared_slide's
            # rule, compiled in law_kernels.shared_frames_kernel)
            r_W, target, n_W, t_W, shared, off_ray = shared_frames_kernel(
                *_floats(p, pose, p_BR, n_B, t_B), SHARED_SLIDE_MAX
            )
            near = off_ray < RAY_GATE
            return _Geometry(p, R_o, r_W, target, n_W, off_ray, near, t_W, shared)
        if not (pushing and self._law == "twist") and not self.numpy_reference:
            # at the plan's places (or the rolled ones), compiled
            r_W, target, n_W, t_W, off_ray = plan_frames_kernel(*_floats(p, pose, p_BR, n_B, t_B))
            return _Geometry(p, R_o, r_W, target, n_W, off_ray, off_ray < RAY_GATE, t_W, 0.0)
        r_W = p_BR @ R_o.T
        target = pose[:2] + r_W
        n_W = n_B @ R_o.T
        t_W = t_B @ R_o.T
        shared = 0.0
        if pushing and self._law == "twist":
            # each robot's place follows it along the object (up to TWIST_SLIDE_MAX): its
            # contact is where it is, and its gap, normal and tangent are measured there
            angles = nearest_places(
                self._object_shape,
                self._theta,
                (p - pose[:2]) @ R_o,
                self._radius,
                TWIST_SLIDE_MAX,
            )
            geo = self._object_shape.contact(angles, self._radius)
            if velocity is not None:
                # ... but not into where its motion turns past TWIST_FOLLOW_ANGLE from the
                # normal (towards 90 deg a no-slip robot slides ever faster: SPEC 11.1)
                steep = motion_angles(velocity, R_o, geo.p_BR, geo.t, geo.z)
                plan = motion_angles(velocity, R_o, self._p_BR, self._t_B, -self._n_B)
                back = (steep > TWIST_FOLLOW_ANGLE) & (steep > plan)
                if np.any(back):
                    geo = self._object_shape.contact(
                        np.where(back, self._theta, angles), self._radius
                    )
            r_W = geo.p_BR @ R_o.T
            shared = pose[:2] + r_W - target
            target = target + shared
            n_W, t_W = geo.n @ R_o.T, geo.t @ R_o.T
        offset = p - target
        off_ray = np.abs(offset[:, 0] * n_W[:, 1] - offset[:, 1] * n_W[:, 0])
        return _Geometry(p, R_o, r_W, target, n_W, off_ray, off_ray < RAY_GATE, t_W, shared)

    def commands(
        self, positions, pose, velocity, forces, phase, keep=None, headings=None
    ) -> np.ndarray:
        """The (n, 2) saturated velocity commands for the given inputs (W) [m/s];
        ``keep`` are the contact keeper's extra inward speeds (n,) [m/s], ``headings``
        the differential robots' (n,) [rad] (the laws "at_b" and "heading")."""
        g = self._geometry(positions, pose, phase >= PHASE_PUSH, velocity)
        if self._follow and phase >= PHASE_PUSH:
            g = self._followed(g, pose)[0]
        return self._commands_and_pressing(g, velocity, forces, phase, keep, headings)[0]

    def _commands_and_pressing(
        self,
        g: _Geometry,
        velocity,
        forces,
        phase,
        keep,
        headings=None,
        task_velocity=None,
        lean=None,
    ):
        """The saturated commands (n, 2) and the part of them that presses rather than
        moves, ``K_VR R_o R_ci f_ci - w_i n_i`` (n, 2): a robot in sticking contact that
        presses as commanded moves at ``u_i`` less that (its *expected velocity*). With
        ``task_velocity`` (law "centre"), ``velocity`` is the commanded twist and the
        contact velocities are :func:`twist_feedforward`'s."""
        p, R_o, r_W, target, n_W, off_ray, near = g[:7]
        if not self.numpy_reference:  # the compiled laws: holonomic "centre", no-slip "twist"
            if self._law == "centre" and not self._headings:
                return self._centre_commands(g, velocity, forces, phase, keep, task_velocity)
            if self._law == "twist" and self._headings and self._places != "follow":
                return self._twist_commands(g, velocity, forces, phase, keep, headings, lean)
        pressing = np.zeros_like(p)
        s = np.clip(2.0 * (off_ray - FUNNEL), 0.0, self._standoff)
        u = self._kp * (target + s[:, None] * n_W - p)
        if phase >= PHASE_PUSH:
            # in contact the preload and the force term set the normal motion: the position
            # term never backs a robot out of the object (where the real surface lies inside
            # the nominal one, e.g. the mesh's facets, it would cancel the preload)
            normal = u[:, 0] * n_W[:, 0] + u[:, 1] * n_W[:, 1]
            outward = np.maximum(normal, 0.0) * near
            if self._headings:
                # differential robots in contact: no tangential position correction (it
                # can only be made by turning, which tilts the motors' force off the normal)
                u = u - (u - normal[:, None] * n_W) * near[:, None]
            if keep is not None:
                outward = outward + keep  # the keeper's extra inward speed
            f = np.reshape(forces, (self._n, 2))
            if self._law == "centre" and task_velocity is not None:
                v_c = twist_feedforward(task_velocity, velocity, r_W, n_W, g.t_W, f[:, 1])
            elif self._law == "centre":
                v_c = contact_velocities(velocity, r_W)
            else:  # the object's velocity at the linearised point B = p + d h
                h = np.stack([np.cos(headings), np.sin(headings)], axis=1)
                v_c = contact_velocities(velocity, p - target + r_W + self._d * h)
                if lean is not None:
                    v_c = v_c + lean
            if (self._places == "rolling" and self._law == "twist") or self._follow:
                f_W = g.t_W * f[:, :1] - n_W * f[:, 1:]  # in the rolled or followed frames
            else:
                f_W = (self._t_B * f[:, :1] - self._n_B * f[:, 1:]) @ R_o.T  # R_o R_BC f
            pushed = u - outward[:, None] * n_W + v_c + self._kv * f_W
            pressing = self._kv * f_W - (0.0 if keep is None else keep[:, None]) * n_W
            if self._law in ("heading", "twist"):  # in contact; off it, as the others
                u, pressing = self._heading_law(
                    g, pushed, pressing, v_c, f, keep, h, normal, velocity[2]
                )
            else:
                u = pushed
        u, scale = self._separate_and_saturate(p, u, with_scale=True)
        return u, pressing * scale[:, None]  # the pressing part is saturated with u

    def _separation_constants(self) -> tuple[float, float, float]:
        """``(distance, SEPARATION_GAIN, max_speed)`` of the robots' separation and
        saturation: pairs closer than ``distance = 2 r + separation`` are pushed apart (0:
        none)."""
        distance = 2 * self._radius + self._separation if self._separation > 0 else 0.0
        return float(distance), SEPARATION_GAIN, float(self._vmax)

    def _twist_contact_constants(self) -> tuple[float, ...]:
        """Law "twist"'s in-contact constants, in the order
        :func:`~drake_push.systems.law_kernels.twist_contact_kernel` takes them (read
        each tick, so a patched module constant takes effect)."""
        return (
            self._d,
            self._kv,
            self._kp,
            TWIST_PLACE_GAIN,
            np.tan(TWIST_PLACE_TILT),
            TWIST_HEADING_GAIN,
            TWIST_FADE_SPEED,
            CONTACT_SLACK,
        )

    def _centre_commands(self, g: _Geometry, velocity, forces, phase, keep, task_velocity):
        """Law "centre"'s commands and pressing parts, compiled
        (:func:`~drake_push.systems.law_kernels.centre_commands_kernel`; the numpy path of
        :meth:`_commands_and_pressing` is its reference)."""
        n = self._n
        twist_ff = task_velocity is not None
        constants = np.array(
            [
                self._kp,
                self._kv,
                self._standoff,
                FUNNEL,
                1.0 if twist_ff else 0.0,
                TWIST_CORRECTION_SPEED,
                TWIST_CORRECTION_RATE,
                *self._separation_constants(),
            ]
        )
        return centre_commands_kernel(
            *_floats(g.p, g.target, g.r_W, g.n_W, g.t_W, g.off_ray),
            np.asarray(g.near, dtype=bool),
            bool(phase >= PHASE_PUSH),
            *_floats(velocity, task_velocity if twist_ff else velocity),
            *_floats(np.reshape(forces, (n, 2)), np.zeros(n) if keep is None else keep),
            constants,
        )

    def _twist_commands(self, g: _Geometry, velocity, forces, phase, keep, headings, lean=None):
        """Law "twist"'s commands and pressing parts (places "shared" and "rolling"),
        compiled (:func:`~drake_push.systems.law_kernels.twist_commands_kernel`; the numpy
        path of :meth:`_commands_and_pressing` and :meth:`_heading_law` is its
        reference)."""
        n = self._n
        shared = g.shared if np.shape(g.shared) == (n, 2) else np.zeros((n, 2))
        constants = np.array(
            [
                self._kp,
                self._kv,
                self._standoff,
                FUNNEL,
                *self._separation_constants(),
                *self._twist_contact_constants(),
            ]
        )
        return twist_commands_kernel(
            *_floats(g.p, g.target, g.r_W, g.n_W, g.t_W, g.off_ray),
            np.asarray(g.near, dtype=bool),
            *_floats(shared),
            bool(phase >= PHASE_PUSH),
            *_floats(velocity, np.reshape(forces, (n, 2))),
            *_floats(np.zeros(n) if keep is None else keep, headings),
            *_floats(np.zeros((n, 2)) if lean is None else lean),
            constants,
        )

    def _heading_law(self, g: _Geometry, u, pressing, v_B, f, keep, h, normal, omega_o=0.0):
        """Law "heading" for differential robots in contact (class docstring): the motion
        part ``m = V(B) + HEADING_GAIN e_t (t . h_perp) h_perp`` sets the heading (feedback
        linearisation
        turns ``B``'s motion, hence the robot, along it), and the pressing speed is added
        along the heading, ``P h``, so it changes only the forward speed: a jammed robot
        turns it into motor force ``F = k_d P`` along ``h``. With the tyres holding the
        motors' tangential part and the contact at its friction limit ``mu``, the normal
        force is ``F / (cos g + mu sin g)`` (``g`` the heading's angle from the inward
        normal), so ``P = (K_VR f_n + w) (cos g + mu |sin g|)`` (with ``cos g < 0``, the
        object coming at the robot, it brakes: ``cos g - mu |sin g|``). A robot outside its
        place adds ``K_PR`` times the gap along the normal and, from ``CONTACT_SLACK`` out,
        presses along the normal too.

        Law "twist" (its heading servo instead of the motion part, and the allocated
        force's part along ``h`` as the pressing speed) runs compiled,
        :func:`~drake_push.systems.law_kernels.twist_contact_kernel`.
        """
        if self._law == "twist":
            n = self._n
            shared = g.shared if np.shape(g.shared) == (n, 2) else np.zeros((n, 2))
            constants = np.array(self._twist_contact_constants(), dtype=float)
            return twist_contact_kernel(
                *_floats(u, pressing, v_B, h, g.target, g.p, shared, g.t_W, g.n_W),
                np.asarray(g.near, dtype=bool),
                *_floats(f, np.zeros(n) if keep is None else keep, normal),
                float(omega_o),
                constants,
            )
        p, target, n_W, near, t_W = g.p, g.target, g.n_W, g.near, g.t_W
        z_W = -n_W
        e = target - p
        e_t = np.sum((e - g.shared) * t_W, axis=1)  # from the plan's place
        # the place correction turns the robot only (its part across the heading): along
        # the heading it would change the forward speed, i.e. the motors' force
        h_perp = np.stack([-h[:, 1], h[:, 0]], axis=1)
        across = np.sum(t_W * h_perp, axis=1)
        motion = v_B + (HEADING_GAIN * e_t * across)[:, None] * h_perp
        cos = np.sum(h * z_W, axis=1)
        sin = np.abs(np.sum(h * t_W, axis=1))
        gap = np.maximum(-normal, 0.0)  # the robot outside its place along the normal [m/s]
        w = 0.0 if keep is None else keep
        # the tyres take the motors' tangential part, the contact at its friction limit
        factor = cos + np.where(cos >= 0.0, 1.0, -1.0) * self._mu * sin
        force = self._kv * np.maximum(f[:, 1], 0.0) + w
        # a robot outside its place closes the gap along the normal, and presses along the
        # normal too once it is CONTACT_SLACK out (turned along the object, it would
        # otherwise close the gap only at cos g of its speed)
        out = np.clip(gap / (self._kp * CONTACT_SLACK), 0.0, 1.0)[:, None]
        speed = force * factor
        along = (1.0 - out) * speed[:, None] * h + out * force[:, None] * z_W
        motion = motion + gap[:, None] * z_W
        return np.where(near[:, None], motion + along, u), np.where(near[:, None], along, pressing)

    def _separate_and_saturate(self, p, u, with_scale: bool = False):
        """Robots never touch: any pair closer than ``2 r + separation`` is pushed apart;
        then each command is saturated at ``max_speed``
        (:func:`~drake_push.systems.law_kernels.separate_and_saturate_kernel`)."""
        distance, gain, vmax = self._separation_constants()
        u, scale = separate_and_saturate_kernel(*_floats(p, u), distance, gain, vmax)
        return (u, scale) if with_scale else u

    def rolled_angles(self, context) -> np.ndarray:
        """The angles [rad] (n,) of the places in use (places "rolling": as rolled so far,
        the plan's before the task and after every move; the plan's otherwise)."""
        if self._places != "rolling" or self._law != "twist":
            return self._theta.copy()
        return (
            context.get_discrete_state(self._roll_state).get_value()[self._n : 2 * self._n].copy()
        )

    def _unrolled(self) -> np.ndarray:
        """The rolling state of places at the contacts in use, not yet rolled."""
        return np.concatenate([self._theta, self._theta, np.full(self._n, np.nan)])

    def _rolled_places(
        self, context, discrete_state, velocity, task_velocity, pose, phase, positions
    ):
        """Places "rolling" (law twist): the rolled angles in use while pushing (None
        otherwise: the plan's places), one :func:`roll_update` per tick with the
        :func:`place_directions` of the commanded twist ``velocity`` at the rolled places,
        rolling at most ``ROLL_SPEED_SHARE`` of the task's speed there and bounded by
        the robots at ``positions`` (W) with ``roll_bound`` if that is > 0
        (:func:`bound_by_robots`); they
        start again from the plan's at every approach, move and new contact set."""
        if self._places != "rolling" or self._law != "twist":
            return None
        state = context.get_discrete_state(self._roll_state).get_value()
        n = self._n
        if phase < PHASE_PUSH or not np.array_equal(state[:n], self._theta):
            discrete_state.set_value(self._roll_state, self._unrolled())
            return None if phase < PHASE_PUSH else self._theta
        rolled, previous = state[n : 2 * n], state[2 * n :]
        geo = self._object_shape.contact(rolled, self._radius)
        p_BR = geo.p_BR
        psi, task_speed = place_motion_kernel(
            *_floats(velocity, task_velocity, pose), p_BR, TWIST_FADE_SPEED
        )  # place_directions, and the task's speed at the places
        # the places roll at most ROLL_SPEED_SHARE of the task's speed at them: a robot rolls
        # as it moves; where the task turns on the spot (a corner of its path) it pivots
        max_turn = ROLL_SPEED_SHARE * task_speed * self._period / self._radius
        rolled_now = rolled
        rolled, psi = roll_update(rolled, previous, psi, self._object_shape, self._radius, max_turn)
        if self._roll_bound > 0:  # controller.rolling_bound
            q_B = (np.reshape(positions, (n, 2)) - pose[:2]) @ rotation(pose[2])
            measured = nearest_places(
                self._object_shape, rolled_now, q_B, self._radius, TWIST_SLIDE_MAX
            )
            arc_speed = np.hypot(geo.dp_BR[:, 0], geo.dp_BR[:, 1])
            rolled = bound_by_robots(
                rolled, rolled_now, measured, self._theta, arc_speed, self._roll_bound
            )
        discrete_state.set_value(self._roll_state, np.concatenate([self._theta, rolled, psi]))
        return state[n : 2 * n]

    def _followed(self, g: _Geometry, pose):
        """Holonomic places "follow" (``follow``): ``(geometry, angles in use or None)``.

        A pushing robot on the ray of the place nearest it, within ``FOLLOW_SLIDE_MAX`` of
        arc of its own (:func:`~drake_push.model.shapes.nearest_places`), is at its contact
        there. Past ``RAY_GATE`` of slide its place follows it, less ``RAY_GATE`` (so a
        robot within the gate is where it was without the rule): the contact frames, the
        lever of its feed-forward and the allocator's grasp map (``places_in_use``) are the
        followed place's, and its target is that place, so nothing pulls it back along the
        object. Pulled back, a robot that presses drags the object by its friction with a
        force the allocator does not know of: paper_bspline_2's turning plan turned 0.4 rad
        past its plan that way; backed out through the funnel instead, a robot that slid
        at a path's corner leaves its contact for seconds (paper_diagonal_2's, 11.8 %;
        docs/closed_loop.md). A robot further than that, or off the ray of every place
        near its own, is off its contact as before (the funnel brings it back). ``None``
        when no place moved (the plan's places, bit for bit)."""
        if np.all(np.hypot(*(g.p - g.target).T) < FOLLOW_CHECK * RAY_GATE):
            # every robot within 9 mm of its place: within its ray gate and under the 1 cm
            # of arc past which a place follows, i.e. the plan's places, checked cheaply.
            # Exact where the robot centres' curve's speed |dp_BR / dtheta| changes by less
            # than 10 % within 1 cm of a place (the dead zone is measured with its speed at
            # the place): every shipped shape's; a small object with small robots (0.1 x
            # 0.03 m, r = 2 cm) can differ by under a millimetre of place
            return g, None
        q_B = (g.p - pose[:2]) @ g.R_o
        shape, theta = self._object_shape, self._theta
        nearest = nearest_places(shape, theta, q_B, self._radius, FOLLOW_SLIDE_MAX)
        at = shape.contact(nearest, self._radius)
        offset = q_B - at.p_BR
        off_nearest = np.abs(offset[:, 0] * at.n[:, 1] - offset[:, 1] * at.n[:, 0])
        near = g.near | (off_nearest < RAY_GATE)
        speed = shape.contact(theta, self._radius).dp_BR
        dead = RAY_GATE / np.maximum(np.hypot(speed[:, 0], speed[:, 1]), 1e-9)  # [rad]
        slid = nearest - theta
        angles = np.where(
            near & (np.abs(slid) > dead), theta + np.sign(slid) * (np.abs(slid) - dead), theta
        )
        moved = angles != theta
        if not moved.any():
            return g._replace(near=near), None
        geo = shape.contact(angles, self._radius)
        r_W = np.where(moved[:, None], geo.p_BR @ g.R_o.T, g.r_W)
        n_W = np.where(moved[:, None], geo.n @ g.R_o.T, g.n_W)
        t_W = np.where(moved[:, None], geo.t @ g.R_o.T, g.t_W)
        target = np.where(moved[:, None], pose[:2] + r_W, g.target)
        # the funnel reads the distance from the nearest place's ray (0 on it)
        off_ray = np.where(moved, np.minimum(g.off_ray, off_nearest), g.off_ray)
        geometry = g._replace(r_W=r_W, target=target, n_W=n_W, t_W=t_W, off_ray=off_ray, near=near)
        return geometry, angles

    def _use_contacts(self, angles) -> None:
        """The contact geometry for the supervisor's ``angles`` (a memo keyed by them;
        a lost robot's NaN angle gets the geometry of angle 0: it is commanded 0)."""
        key = angles.tobytes()
        if key == self._contacts_key:
            return
        geo = self._shape.contact(np.where(np.isfinite(angles), angles, 0.0), self._radius)
        self._p_BR, self._t_B, self._n_B = geo.p_BR, geo.t, geo.n
        self._theta = np.asarray(geo.theta, dtype=float)
        self._contacts_key = key

    def _path(self, start, end) -> RepositioningPath:
        key = (start.tobytes(), end.tobytes())
        if self._path_memo[0] != key:
            standoff, speed = self._reposition
            path = RepositioningPath(self._shape, self._radius, start, end, standoff, speed)
            self._path_memo = (key, path)
        return self._path_memo[1]

    def _move(self, move) -> RepositioningPath | UnicycleRepositioning:
        """The move ``move`` (the state ``[t0, from (n), to (n), headings at t0 (n, B)]``)
        as a path, or for differential robots its turn-move-turn plan (a memo)."""
        n = self._n
        path = self._path(move[1 : 1 + n], move[1 + n : 1 + 2 * n])
        if not self._headings:
            return path
        key = move[1:].tobytes()
        if self._unicycle_memo[0] != key:
            path = within_speed(path, REPOSITION_PEAK_SPEED * self._vmax)
            plan = UnicycleRepositioning(path, move[1 + 2 * n :], REPOSITION_TURN_RATE)
            self._unicycle_memo = (key, plan)
        return self._unicycle_memo[1]

    def _move_state_at(self, context, start, end, working, pose) -> np.ndarray:
        """A new move's state from ``start`` to ``end`` (n) [rad] now; the robots'
        headings (B) for differential robots (NaN for lost robots and holonomic ones)."""
        headings = np.full(self._n, np.nan)
        if self._headings:
            headings = np.where(working, self._robot_headings.Eval(context) - pose[2], np.nan)
        zero = np.where(working, start, 0.0), np.where(working, end, 0.0)
        return np.concatenate([[context.get_time()], *zero, headings])

    def _repositioning(self, context, discrete_state, angles, working):
        """Commands along the re-positioning paths (working robots; 0 for the others) and
        the velocities expected of them."""
        n = self._n
        move = context.get_discrete_state(self._move_state).get_value().copy()
        pose = self._pose.Eval(context)
        R_o = rotation(pose[2])
        p = np.reshape(self._positions.Eval(context), (n, 2))
        if np.isnan(move[0]):  # the first tick of the move: from the angles in use
            start = context.get_discrete_state(self._in_use_state).get_value()
            if self._headings or self._follow:  # from where they are (places slide, follow)
                start = present_angles(self._shape, self._radius, start, (p - pose[:2]) @ R_o)
            move = self._move_state_at(context, start, angles, working, pose)
            discrete_state.set_value(self._move_state, move)
        elif not np.array_equal(move[1 + n : 1 + 2 * n], np.where(working, angles, 0.0)):
            # new contacts mid-way (a robot lost): a new move from where the robots are
            here, _ = self._move(move).angles_and_offsets(context.get_time() - move[0])
            move = self._move_state_at(context, here, angles, working, pose)
            discrete_state.set_value(self._move_state, move)
        elapsed = context.get_time() - move[0]
        if self._headings:
            turning, u = self._unicycle(context, discrete_state, self._move(move), elapsed, pose)
        else:
            path = self._move(move)
            target = pose[:2] + path.targets(elapsed) @ R_o.T
            u = path.velocities(elapsed) @ R_o.T + REPOSITION_GAIN * (target - p)
        u = self._separate_and_saturate(p, np.where(working[:, None], u, 0.0))
        u = u * working[:, None]
        if not self._headings:
            return u, u
        # a robot turning on the spot (its desired heading finite) moves its point at d omega
        phi = self._robot_headings.Eval(context)
        spin = np.where(np.isfinite(turning), TURN_GAIN * wrap_angle(turning - phi), 0.0)
        turned = point_velocity(np.zeros(n), spin, phi, self._d)
        return u, np.where(np.isfinite(turning)[:, None], turned, u)

    def _unicycle(self, context, discrete_state, plan, elapsed, pose):
        """Differential robots' re-positioning (:mod:`drake_push.planning.unicycle`):
        ``(desired headings (n), commands (n, 2))``. Along the plan, Kanayama's law
        (:func:`~drake_push.systems.differential_drive.track_unicycle`) as the command of
        the linearised point; a robot whose move is over does what ends the approach: the
        approach law to its place, and there the turn to the heading it will push with
        (:func:`desired_headings` of the task's velocity at the paused clock)."""
        ref = plan.reference(elapsed)
        R_o = rotation(pose[2])
        g = self._geometry(self._positions.Eval(context), pose)
        phi = self._robot_headings.Eval(context)
        p_ref = pose[:2] + ref.p @ R_o.T
        v, omega = track_unicycle(g.p, phi, p_ref, ref.phi + pose[2], ref.v, ref.omega)
        s = np.clip(2.0 * (g.off_ray - FUNNEL), 0.0, self._standoff)  # the approach law
        park_v, park_omega = park_unicycle(g.p, phi, g.target + s[:, None] * g.n_W, self._kp)
        parked = point_velocity(park_v, park_omega, phi, self._d)  # a unicycle's parking
        u = np.where(ref.done[:, None], parked, point_velocity(v, omega, phi, self._d))
        velocity = self._velocity.Eval(context)  # the task's, at the paused clock
        want = desired_headings(contact_velocities(velocity, g.r_W), g.n_W, self._law == "twist")
        placed = ref.done & (np.hypot(*(g.target - g.p).T) < self._place_tolerance)
        heading = np.where(placed, want, np.nan)
        discrete_state.set_value(self._heading_state, heading)
        return heading, u

    def sensed_forces(self, context) -> np.ndarray:
        """The normal forces (n,) [N] the lean read from each robot's drive on the last
        tick (:func:`~drake_push.systems.lean.drive_forces` along the inward normals; 0 with
        the lean off)."""
        return context.get_discrete_state(self._force_state).get_value().copy()

    def _lean(self, context, discrete_state, g: _Geometry, forces, phase, headings, working):
        """The lean's velocities (n, 2) [m/s] for this tick
        (:mod:`~drake_push.systems.lean`), and the tyres' deflections integrated over the
        last tick into the state:
        each pushing robot at its contact turns into the object while its drive presses
        less than the preload (``keep_force``)."""
        velocities = np.reshape(self._robot_velocities.Eval(context), (self._n, 2))
        deflection = deflection_update(
            context.get_discrete_state(self._deflection_state).get_value(),
            velocities,
            headings,
            self._period,
        )
        discrete_state.set_value(self._deflection_state, deflection)
        u_now = context.get_discrete_state(self._u_state).get_value()
        inward = -g.n_W
        drive = drive_forces(
            deflection,
            u_now,
            velocities,
            headings,
            damping=1.0 / self._kv,
            stiffness=self._lean_stiffness,
        )
        f_hat = np.sum(drive * inward, axis=1)
        discrete_state.set_value(self._force_state, f_hat)
        active = g.near & (phase >= PHASE_PUSH)
        if working is not None:
            active = active & working
        offset = g.p - g.target
        gap = offset[:, 0] * g.n_W[:, 0] + offset[:, 1] * g.n_W[:, 1]
        w, integral = lean_speeds(
            context.get_discrete_state(self._lean_state).get_value(),
            np.full(self._n, self._keep_force),
            f_hat,
            gap,
            active,
            np.hypot(velocities[:, 0], velocities[:, 1]) / TWIST_FADE_SPEED,
            rate=self._lean_rate,
            stiffness=self._lean_stiffness,
            max_speed=LEAN_MAX_SPEED,
            dt=self._period,
        )
        discrete_state.set_value(self._lean_state, integral)
        return lean_velocities(w, headings, inward)

    def _update(self, context, discrete_state):
        phase = self._phase.Eval(context)[0]
        if self._shape is not None:
            angles = self._angles.Eval(context)
            working = self._working.Eval(context) > 0.5
            self._use_contacts(angles)
            if phase == PHASE_REPOSITION:
                u, expected = self._repositioning(context, discrete_state, angles, working)
                discrete_state.set_value(self._u_state, u.ravel())
                discrete_state.set_value(self._expected_state, expected.ravel())
                discrete_state.set_value(self._keep_state, np.zeros(self._n))
                discrete_state.set_value(self._deflection_state, np.zeros(self._n))
                discrete_state.set_value(self._lean_state, np.zeros(self._n))
                discrete_state.set_value(self._in_use_state, angles)
                discrete_state.set_value(self._roll_state, self._unrolled())
                discrete_state.set_value(self._places_state, angles)
                discrete_state.set_value(self._gate_state, np.full(self._n, np.nan))
                discrete_state.set_value(self._at_contact_state, np.zeros(self._n))
                return
            discrete_state.set_value(self._move_state, np.full(3 * self._n + 1, np.nan))
            discrete_state.set_value(self._in_use_state, angles)
            if not working.all():
                self._update_push(context, discrete_state, phase, working)
                return
        self._update_push(context, discrete_state, phase, None)

    def _update_push(self, context, discrete_state, phase, working):
        """The approach and push law of the class docstring (``working``: None = all)."""
        pose = self._pose.Eval(context)
        velocity = task_velocity = self._velocity.Eval(context)
        if self._law == "twist" or self._twist_feedforward:
            velocity = commanded_twist(
                velocity,
                self._desired_pose.Eval(context),
                pose,
                self._twist_gains,
            )
        positions = self._positions.Eval(context)
        rolled = self._rolled_places(
            context, discrete_state, velocity, task_velocity, pose, phase, positions
        )
        g = self._geometry(positions, pose, phase >= PHASE_PUSH, velocity, rolled)
        if self._follow and phase >= PHASE_PUSH:
            g, rolled = self._followed(g, pose)
        if self._gate_filter > 0:  # noisy poses: the gate on the low-passed distance
            filtered = context.get_discrete_state(self._gate_state).get_value()
            at_contact = context.get_discrete_state(self._at_contact_state).get_value() > 0.5
            if phase < PHASE_PUSH:  # each push starts afresh
                filtered, at_contact = np.full(self._n, np.nan), np.zeros(self._n, bool)
            filtered = gate_distances(filtered, g.off_ray, self._period, self._gate_filter)
            near = gate_contacts(at_contact, filtered)
            discrete_state.set_value(self._gate_state, filtered)
            discrete_state.set_value(self._at_contact_state, near.astype(float))
            g = g._replace(near=near)
        forces = self._forces.Eval(context)
        keep = None
        if self._keep_rate > 0 and self._lean_rate <= 0:  # the lean keeps no-slip contacts
            n_W = g.n_W
            damping = 1.0 / self._kv
            u_now = context.get_discrete_state(self._u_state).get_value()
            velocities = self._robot_velocities.Eval(context)
            active = g.near & (phase >= PHASE_PUSH)
            if self.numpy_reference:
                f_act = actuator_forces(u_now, velocities, damping)
                keep = keep_update(
                    context.get_discrete_state(self._keep_state).get_value(),
                    -(f_act[:, 0] * n_W[:, 0] + f_act[:, 1] * n_W[:, 1]),
                    self._keep_force,
                    rate=self._keep_rate,
                    damping=damping,
                    dt=self._period,
                    active=active,
                )
            else:  # the same, compiled (law_kernels.keep_kernel)
                keep = keep_kernel(
                    *_floats(context.get_discrete_state(self._keep_state).get_value()),
                    *_floats(u_now, velocities, n_W),
                    np.asarray(active, dtype=bool),
                    float(self._keep_force),
                    np.array([self._keep_rate, damping, self._period, KEEP_MAX_SPEED]),
                )
        headings = self._robot_headings.Eval(context) if self._law != "centre" else None
        lean = None
        if self._lean_rate > 0:
            lean = self._lean(context, discrete_state, g, forces, phase, headings, working)
        u, pressing = self._commands_and_pressing(
            g,
            velocity,
            forces,
            phase,
            keep,
            headings,
            task_velocity if self._twist_feedforward else None,
            lean,
        )
        if working is not None:  # lost robots get nothing (their actuators are dead)
            u = u * working[:, None]
            pressing = pressing * working[:, None]
            keep = None if keep is None else keep * working
        discrete_state.set_value(self._u_state, u.ravel())
        discrete_state.set_value(self._expected_state, (u - pressing).ravel())
        places = self._theta if rolled is None else rolled
        if working is not None:
            places = np.where(working, places, np.nan)
        discrete_state.set_value(self._places_state, places)
        if keep is not None:
            discrete_state.set_value(self._keep_state, keep)
        if self._headings:  # approach: a robot at its place turns the way it will move
            heading = np.full(self._n, np.nan)
            if phase < PHASE_PUSH:  # start_headings from this tick's geometry
                v_c = contact_velocities(self._start_velocity, g.r_W)
                want = desired_headings(v_c, g.n_W, self._law == "twist")
                placed = np.hypot(*(g.target - g.p).T) < self._place_tolerance
                heading = np.where(placed, want, np.nan)
            discrete_state.set_value(self._heading_state, heading)

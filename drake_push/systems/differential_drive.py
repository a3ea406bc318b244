"""Input-output feedback linearisation of differential-drive robots (the paper's e-pucks).

A differential-drive robot at heading ``phi`` (``h = [cos phi, sin phi]``, ``h_perp =
[-sin phi, cos phi]``) moves its axle centre ``c`` at ``v h`` and turns at ``omega``; it
cannot move sideways. The point ``P = c + d h``, ``d`` ahead of the axle, moves at

    P' = v h + d omega h_perp,

which is invertible for ``d > 0``: commanding

    v = h . u = cos(phi) u_x + sin(phi) u_y,
    omega = h_perp . u / d = (-sin(phi) u_x + cos(phi) u_y) / d

makes ``P' = u`` exactly: ``P`` is the single integrator of paper eq. 1. The wheels (radius
``r_w``, ``a`` apart) then turn at

    omega_R = (v + omega a / 2) / r_w,      omega_L = (v - omega a / 2) / r_w,

and saturation scales both by one factor, ``min(1, omega_max / max |omega_R|, |omega_L|)``,
so ``v / omega`` and hence the direction of ``P'`` are kept.

The contact targets account for the offset. The robot law
(:class:`~drake_push.systems.robot_controller.RobotController`) computes ``u_i`` for
the bumper centre, which is the axle centre ``c``, towards its place ``p*_i``. ``P``'s
place is ``p*_i + d h`` (the robot at its place with its present heading), so ``P``'s
position term ``K_PR ((p*_i + d h) - P) = K_PR (p*_i - c)`` is the centre's and ``u_i``
drives ``P`` as it is. The bumper is a ring about ``c``, so the heading does not change
where the robot touches the object; in steady motion the heading turns until ``c``
moves with ``u_i``.

Turning on the spot: where ``desired_headings`` is finite (the approach, once a robot is
at its place: the law asks it to face the way its contact will move at the task's start,
:func:`~drake_push.systems.robot_controller.start_headings`), the robot only turns,
``v = 0``, ``omega = TURN_GAIN wrap(phi* - phi)``. Feedback linearisation cannot do
that: it steers ``P``, two outputs of a three-degree-of-freedom robot, and a robot at its
place with the wrong heading would stay so.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_push.jit import kernel
from drake_push.model.dynamics import wrap_angle

TURN_GAIN = 2.0  # turning on the spot towards a desired heading [1/s]
# tracking a moving pose (track_unicycle): the errors along the heading and of the
# heading made good at this rate [1/s], the error across it at K_Y v_ref [1/(m s)] (1.9 1/s
# of lateral decay at 8 cm/s: v_ref^2 K_Y / TRACK_GAIN)
TRACK_GAIN = 5.0
TRACK_LATERAL_GAIN = 1500.0  # K_Y [1/m^2]
TRACK_ALIGN = 0.3  # ... moving at (1 - |e_phi| / TRACK_ALIGN) of that speed, none past it [rad]
PARK_STILL = 2e-4  # park_unicycle leaves the heading alone this near its target [m]


def linearise(u, phi, d: float) -> tuple[np.ndarray, np.ndarray]:
    """``(v, omega)`` that move the point ``d`` ahead of each axle at ``u`` (n, 2) [m/s]
    for headings ``phi`` (n,) [rad]: forward speeds [m/s] and turn rates [rad/s]."""
    u = np.reshape(u, (-1, 2))
    c, s = np.cos(phi), np.sin(phi)
    return c * u[:, 0] + s * u[:, 1], (-s * u[:, 0] + c * u[:, 1]) / d


def point_velocity(v, omega, phi, d: float) -> np.ndarray:
    """``P' = v h + d omega h_perp`` (n, 2) [m/s]: the unicycle kinematics of the point
    ``d`` ahead of the axle (the inverse of :func:`linearise`)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([v * c - d * omega * s, v * s + d * omega * c], axis=1)


def track_unicycle(p, phi, p_ref, phi_ref, v_ref, omega_ref) -> tuple[np.ndarray, np.ndarray]:
    """``(v, omega)`` that bring robots at centres ``p`` (n, 2) [m] and headings ``phi``
    (n,) [rad] onto a moving reference ``p_ref``, ``phi_ref`` that goes at forward speeds
    ``v_ref`` [m/s] and turn rates ``omega_ref`` [rad/s] (all W). Kanayama's law, with the
    errors in the robot's frame ``e_x = h . (p_ref - p)``, ``e_y = h_perp . (p_ref - p)``,
    ``e_phi = wrap(phi_ref - phi)``:

        v = (v_ref cos e_phi + TRACK_GAIN e_x) max(0, 1 - |e_phi| / TRACK_ALIGN),
        omega = omega_ref + TRACK_LATERAL_GAIN v_ref e_y + TRACK_GAIN sin e_phi.

    The heading term does not scale with ``v_ref`` (Kanayama's ``v_ref k_theta``), so it
    holds the heading in a turn on the spot and keeps its sign driving backwards, where
    the lateral term, by ``v_ref``'s sign, still turns the right way. The last factor is
    not Kanayama's: a robot that lags a turn of its plan (turning against the object it
    pressed on) waits for it rather than set off across its path, into its neighbour, as
    a re-positioning robot did beside a lost one."""
    p, p_ref = np.reshape(p, (-1, 2)), np.reshape(p_ref, (-1, 2))
    c, s = np.cos(phi), np.sin(phi)
    e = p_ref - p
    e_x, e_y = c * e[:, 0] + s * e[:, 1], -s * e[:, 0] + c * e[:, 1]
    e_phi = wrap_angle(np.asarray(phi_ref) - phi)
    v = np.asarray(v_ref) * np.cos(e_phi) + TRACK_GAIN * e_x
    omega = np.asarray(omega_ref) + TRACK_LATERAL_GAIN * np.asarray(v_ref) * e_y
    v = v * np.clip(1.0 - np.abs(e_phi) / TRACK_ALIGN, 0.0, 1.0)
    return v, omega + TRACK_GAIN * np.sin(e_phi)


def park_unicycle(p, phi, target, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """``(v, omega)`` that bring robots at centres ``p`` (n, 2) [m], headings ``phi`` (n,)
    [rad] to the points ``target`` (n, 2) (W), position only: turn towards the target (or
    away from it, driving backwards, where that is the shorter turn) at ``TURN_GAIN``
    times the heading's error, and drive at ``gain`` [1/s] times the error's part along
    the heading. The distance decays at ``gain`` once the heading is on the line, from any
    side: feedback linearisation of a point ahead (``u = gain (target - p)`` for that
    point) closes a sideways error only through its heading's zero dynamics, as ``1 /
    sqrt(t)`` (test ``test_parking_closes_a_sideways_error_that_linearisation_creeps_over``).
    Within ``PARK_STILL`` of the target the heading is left alone (the direction to it is
    noise there)."""
    p, target = np.reshape(p, (-1, 2)), np.reshape(target, (-1, 2))
    phi = np.asarray(phi, dtype=float)
    e = target - p
    c, s = np.cos(phi), np.sin(phi)
    along = c * e[:, 0] + s * e[:, 1]
    across = -s * e[:, 0] + c * e[:, 1]
    # the angle from the heading to the line to the target, within +-90 deg (backwards)
    delta = np.arctan(across / np.where(np.abs(along) > 1e-12, along, 1e-12))
    far = np.hypot(e[:, 0], e[:, 1]) > PARK_STILL
    return gain * along, np.where(far, TURN_GAIN * delta, 0.0)


def wheel_speeds(v, omega, *, wheel_radius: float, axle_length: float) -> np.ndarray:
    """``[omega_L, omega_R]`` per robot (n, 2) [rad/s] for forward speeds ``v`` [m/s] and
    turn rates ``omega`` [rad/s]."""
    half = 0.5 * axle_length * np.asarray(omega)
    return np.stack([np.asarray(v) - half, np.asarray(v) + half], axis=1) / wheel_radius


def unicycle(wheels, *, wheel_radius: float, axle_length: float) -> tuple[np.ndarray, np.ndarray]:
    """``(v, omega)`` of wheel speeds ``[omega_L, omega_R]`` (n, 2) [rad/s]."""
    w = np.reshape(wheels, (-1, 2)) * wheel_radius
    return 0.5 * (w[:, 0] + w[:, 1]), (w[:, 1] - w[:, 0]) / axle_length


def saturate_wheels(wheels, max_wheel_speed: float) -> np.ndarray:
    """Each robot's two wheel speeds (n, 2) scaled by one factor so neither exceeds
    ``max_wheel_speed`` [rad/s]: the ratio ``v / omega``, so the direction of motion,
    is kept."""
    w = np.reshape(wheels, (-1, 2))
    peak = np.max(np.abs(w), axis=1)
    return w * np.minimum(1.0, max_wheel_speed / np.maximum(peak, 1e-12))[:, None]


class FeedbackLinearization(LeafSystem):
    """The single-integrator commands ``u_i`` as differential-drive wheel speeds.

    .. pydrake_system::

        name: FeedbackLinearization
        input_ports:
        - velocity_commands
        - robot_headings
        - desired_headings
        output_ports:
        - wheel_speeds

    ``velocity_commands`` ``u_i`` (2n, W) [m/s] drive the points ``control_point`` ahead
    of the axles; where ``desired_headings`` (n) [rad] is finite the robot instead turns
    on the spot towards it (module docstring); ``robot_headings`` (n) [rad]; ``wheel_speeds`` are
    ``[omega_L, omega_R]`` per robot (2n) [rad/s], saturated at ``max_wheel_speed``
    keeping the direction of motion. No state: the output follows the inputs.
    """

    def __init__(
        self,
        count: int,
        *,
        control_point: float,
        wheel_radius: float,
        axle_length: float,
        max_wheel_speed: float,
    ):
        """``control_point`` d [m], ``wheel_radius`` [m], ``axle_length`` [m],
        ``max_wheel_speed`` [rad/s]."""
        super().__init__()
        self._d, self._r, self._a = control_point, wheel_radius, axle_length
        self._max = max_wheel_speed
        self._u = self.DeclareVectorInputPort("velocity_commands", 2 * count)
        self._phi = self.DeclareVectorInputPort("robot_headings", count)
        self._phi_star = self.DeclareVectorInputPort("desired_headings", count)
        self._wheels = self.DeclareVectorOutputPort("wheel_speeds", 2 * count, self._calc)

    def get_velocity_commands_input_port(self):
        return self._u

    def get_robot_headings_input_port(self):
        return self._phi

    def get_desired_headings_input_port(self):
        return self._phi_star

    def get_wheel_speeds_output_port(self):
        return self._wheels

    def wheels(self, u, phi, phi_star) -> np.ndarray:
        """The saturated wheel speeds (n, 2) [rad/s] for commands ``u`` (n, 2), headings
        and desired headings (n,; NaN: none): :func:`linearise`, the turn on the spot,
        :func:`wheel_speeds` and :func:`saturate_wheels` (:func:`wheel_commands`, compiled,
        gives the same numbers in one pass)."""
        v, omega = linearise(u, phi, self._d)
        turn = TURN_GAIN * wrap_angle(np.asarray(phi_star) - phi)
        on_spot = np.isfinite(turn)
        v, omega = np.where(on_spot, 0.0, v), np.where(on_spot, turn, omega)
        w = wheel_speeds(v, omega, wheel_radius=self._r, axle_length=self._a)
        return saturate_wheels(w, self._max)

    def _calc(self, context, output):
        wheels = wheel_commands(
            self._u.Eval(context),
            self._phi.Eval(context),
            self._phi_star.Eval(context),
            self._d,
            self._r,
            self._a,
            self._max,
            TURN_GAIN,
        )
        output.SetFromVector(wheels)


@kernel
def wheel_commands(u, phi, phi_star, d, wheel_radius, axle_length, max_wheel_speed, turn_gain):
    """:meth:`FeedbackLinearization.wheels` in one compiled pass (:mod:`drake_push.jit`):
    the saturated ``[omega_L, omega_R]`` per robot, flat (2n) [rad/s], for commands ``u``
    (2n) [m/s], headings ``phi`` and desired headings ``phi_star`` (n; NaN: none) [rad],
    turning on the spot at ``turn_gain`` [1/s] (``TURN_GAIN``)."""
    out = np.empty(2 * phi.shape[0])
    for i in range(phi.shape[0]):
        c, s = np.cos(phi[i]), np.sin(phi[i])
        v = c * u[2 * i] + s * u[2 * i + 1]
        omega = (-s * u[2 * i] + c * u[2 * i + 1]) / d
        wrapped = np.mod(phi_star[i] - phi[i] + np.pi, 2 * np.pi) - np.pi
        turn = turn_gain * (np.pi if wrapped == -np.pi else wrapped)
        if np.isfinite(turn):  # turn on the spot
            v, omega = 0.0, turn
        half = 0.5 * axle_length * omega
        left, right = (v - half) / wheel_radius, (v + half) / wheel_radius
        peak = max(abs(left), abs(right))
        scale = min(1.0, max_wheel_speed / max(peak, 1e-12))
        out[2 * i], out[2 * i + 1] = left * scale, right * scale
    return out


def wheel_motion(v, omega, *, axle_length: float) -> np.ndarray:
    """``[v, a omega / 2]`` per robot (n, 2) [m/s]: the mean and half the difference of
    the wheels' rim speeds (``(v_R + v_L) / 2``, ``(v_R - v_L) / 2``) for forward speeds
    ``v`` [m/s] and turn rates ``omega`` [rad/s]. What a robot's wheel encoders see: a
    robot turning on the spot moves its wheels though its centre stands still."""
    return np.stack([np.asarray(v, dtype=float), 0.5 * axle_length * np.asarray(omega)], axis=1)


@kernel
def command_wheel_motion(u, phi, d, axle_length):
    """:func:`wheel_motion` of :func:`linearise` in one compiled pass: the wheel motion
    ``[v, a omega / 2]`` per robot, flat (2n) [m/s], that moves the points ``d`` [m]
    ahead of the axles at ``u`` (2n) [m/s], the robots at headings ``phi`` (n) [rad]."""
    out = np.empty(2 * phi.shape[0])
    for i in range(phi.shape[0]):
        c, s = np.cos(phi[i]), np.sin(phi[i])
        out[2 * i] = c * u[2 * i] + s * u[2 * i + 1]
        out[2 * i + 1] = 0.5 * axle_length * ((-s * u[2 * i] + c * u[2 * i + 1]) / d)
    return out


class WheelOdometry(LeafSystem):
    """The differential robots' wheel motion, :func:`wheel_motion` of their states.

    .. pydrake_system::

        name: WheelOdometry
        input_ports:
        - robot_states
        output_ports:
        - wheel_motion

    ``robot_states`` are ``[x, y, phi, v_x, v_y, omega]`` per robot (6n; the axle
    centre's, W); ``wheel_motion`` is ``[v, a omega / 2]`` per robot (2n) [m/s], ``v =
    h . c'`` the forward speed (the wheels do not slip sideways) and ``a`` the axle
    length. The loss detector compares it with the commands' (robot_loss.py). No state:
    the output follows the input.
    """

    def __init__(self, count: int, *, axle_length: float):
        """``axle_length`` a [m]."""
        super().__init__()
        self._a = axle_length
        self._states = self.DeclareVectorInputPort("robot_states", 6 * count)
        self._output = self.DeclareVectorOutputPort("wheel_motion", 2 * count, self._calc)

    def get_robot_states_input_port(self):
        return self._states

    def get_wheel_motion_output_port(self):
        return self._output

    def odometry(self, states) -> np.ndarray:
        """``wheel_motion`` (2n) of ``robot_states`` (6n), in numpy (the reference of
        :func:`odometry_kernel`, which the output port runs)."""
        x = np.reshape(states, (-1, 6))
        phi = x[:, 2]
        v = np.cos(phi) * x[:, 3] + np.sin(phi) * x[:, 4]
        return wheel_motion(v, x[:, 5], axle_length=self._a).ravel()

    def _calc(self, context, output):
        output.SetFromVector(odometry_kernel(self._states.Eval(context), float(self._a)))


@kernel
def odometry_kernel(states, axle_length):
    """:meth:`WheelOdometry.odometry` in one compiled pass: ``[v, a omega / 2]`` per robot
    (2n) [m/s] of ``[x, y, phi, v_x, v_y, omega]`` per robot (6n)."""
    n = states.shape[0] // 6
    out = np.empty(2 * n)
    for i in range(n):
        phi = states[6 * i + 2]
        out[2 * i] = np.cos(phi) * states[6 * i + 3] + np.sin(phi) * states[6 * i + 4]
        out[2 * i + 1] = 0.5 * axle_length * states[6 * i + 5]
    return out

"""The robot law's per-tick kernels, compiled (:mod:`drake_push.jit`), each beside the
numpy reference the tests hold it to (1e-12, ``tests/test_kernels.py``).

For every robot: the plan's contact frames, the commanded twist, the approach funnel's
position term, the push terms, the contact keeper and the separation and saturation of
the commands. For holonomic robots (law "centre"): the commands with the twist
feed-forward. For differential robots (law "twist", places "shared" and "rolling"): the
commands, the heading servo, the places' motion and roll, the shared-slide frames
(:func:`shared_slide`'s rule) and the in-contact step. The laws' commands
(:func:`centre_commands_kernel`, :func:`twist_commands_kernel`, and the steps they share)
and the keeper are held to the class's own numpy path instead
(``RobotController.numpy_reference``, ``robot_controller.keep_update``).
:class:`~drake_push.systems.robot_controller.RobotController` documents what each step
computes; its functions :func:`~drake_push.systems.robot_controller.heading_servo`,
:func:`~drake_push.systems.robot_controller.place_directions` and
:func:`~drake_push.systems.robot_controller.roll_update` call them. On 3-4 robots numpy
spends its time in dispatch (a microsecond or more per operation, some 150 operations a
tick in these steps); each kernel does its step in one pass. The law's constants are
arguments, not globals: a compiled kernel would freeze a global's value (and its on-disk
cache would keep it).
"""

from __future__ import annotations

import numpy as np

from drake_push.jit import kernel


@kernel
def heading_servo_kernel(h, v_c, omega_o, d, gain, fade):
    """The heading servo's commands of the points ``B`` (n, 2) [m/s] for headings ``h``
    and place velocities ``v_c`` (n, 2), the object's turn rate ``omega_o`` [rad/s], the
    control point ``d`` [m], the servo's rate ``gain`` [1/s] in full from ``fade`` [m/s]."""
    out = np.empty((h.shape[0], 2))
    for i in range(h.shape[0]):
        hx, hy = h[i, 0], h[i, 1]
        forward = hx * v_c[i, 0] + hy * v_c[i, 1]
        across = -hy * v_c[i, 0] + hx * v_c[i, 1]
        delta = np.arctan(across / (forward if abs(forward) > 1e-12 else 1e-12))
        rate = gain * min(1.0, np.hypot(forward, across) / fade)
        turn = d * (omega_o + rate * delta)
        out[i, 0] = forward * hx + turn * -hy
        out[i, 1] = forward * hy + turn * hx
    return out


def heading_servo_reference(h, v_c, omega_o, d, gain, fade):
    """:func:`heading_servo_kernel` in numpy."""
    h_perp = np.stack([-h[:, 1], h[:, 0]], axis=1)
    forward = np.sum(h * v_c, axis=1)
    across = np.sum(h_perp * v_c, axis=1)
    delta = np.arctan(across / np.where(np.abs(forward) > 1e-12, forward, 1e-12))
    rate = gain * np.minimum(1.0, np.hypot(forward, across) / fade)
    omega = omega_o + rate * delta
    return forward[:, None] * h + (d * omega)[:, None] * h_perp


@kernel
def place_motion_kernel(velocity, task_velocity, pose, p_BR, fade):
    """``(directions, task_speeds)`` (n,) each: the directions (B) [rad] of the object's
    motion at the places ``p_BR`` (n, 2, B) when the object at ``pose`` moves at
    ``velocity`` (W), NaN where the task's own motion ``task_velocity`` moves the place
    slower than ``fade`` [m/s]; and that speed of the task at each place [m/s]."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    n = p_BR.shape[0]
    directions, speeds = np.empty(n), np.empty(n)
    for i in range(n):
        rx = p_BR[i, 0] * c + p_BR[i, 1] * -s  # r_W = R_o p_BR
        ry = p_BR[i, 0] * s + p_BR[i, 1] * c
        vx = velocity[0] + velocity[2] * -ry
        vy = velocity[1] + velocity[2] * rx
        bx, by = vx * c + vy * s, vx * -s + vy * c  # R_o^T v: in B
        tx = task_velocity[0] + task_velocity[2] * -ry
        ty = task_velocity[1] + task_velocity[2] * rx
        speeds[i] = np.hypot(tx, ty)
        directions[i] = np.arctan2(by, bx) if speeds[i] >= fade else np.nan
    return directions, speeds


def place_motion_reference(velocity, task_velocity, pose, p_BR, fade):
    """:func:`place_motion_kernel` in numpy."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R_o = np.array([[c, -s], [s, c]])
    r_W = p_BR @ R_o.T
    turn = np.stack([-r_W[:, 1], r_W[:, 0]], axis=1)
    v_B = (velocity[:2] + velocity[2] * turn) @ R_o
    task = task_velocity[:2] + task_velocity[2] * turn
    speeds = np.hypot(task[:, 0], task[:, 1])
    return np.where(speeds >= fade, np.arctan2(v_B[:, 1], v_B[:, 0]), np.nan), speeds


@kernel
def roll_kernel(angles, previous, directions, speed, radius, max_turn):
    """``(angles', previous')`` (n,) each [rad]: one tick of places rolling, from the
    places' ``angles``, the directions their robots headed along at the last roll
    (``previous``) and now (``directions``; NaN in either: no roll), the places' speed
    along the robots' centre curve ``|dp_BR/dtheta|`` [m/rad], the robot ``radius`` [m]
    and the largest turn per tick ``max_turn`` (n,) [rad]."""
    n = angles.shape[0]
    out, rolled = np.empty(n), np.empty(n)
    for i in range(n):
        step = directions[i] - previous[i]
        if np.isfinite(step):  # modulo pi: a reversal is no turn
            step = np.mod(step + np.pi / 2, np.pi) - np.pi / 2
        else:
            step = 0.0
        step = min(max(step, -max_turn[i]), max_turn[i])
        out[i] = angles[i] + radius * step / speed[i]
        rolled[i] = previous[i] + step if np.isfinite(previous[i]) else directions[i]
    return out, rolled


def roll_reference(angles, previous, directions, speed, radius, max_turn):
    """:func:`roll_kernel` in numpy."""
    step = directions - previous
    ok = np.isfinite(step)
    step = np.where(ok, np.mod(np.where(ok, step, 0.0) + np.pi / 2, np.pi) - np.pi / 2, 0.0)
    step = np.clip(step, -max_turn, max_turn)
    rolled = np.where(np.isfinite(previous), previous + step, directions)
    return angles + radius * step / speed, rolled


@kernel
def separate_and_saturate_kernel(p, u, distance, gain, vmax):
    """``(u', scale)``: the commands ``u`` (n, 2) [m/s] of robots at ``p`` (n, 2) [m] with
    every pair closer than ``distance`` [m] pushed apart at ``gain`` [1/s] times the
    overlap (``distance`` <= 0: none), then each scaled to at most ``vmax`` [m/s] by
    ``scale`` (n,)."""
    n = p.shape[0]
    out, scale = u.copy(), np.empty(n)
    if distance > 0:
        for i in range(n):
            push_x, push_y = 0.0, 0.0
            for j in range(n):
                dx, dy = p[i, 0] - p[j, 0], p[i, 1] - p[j, 1]
                dist = np.sqrt(dx * dx + dy * dy)
                overlap = max(distance - dist, 0.0) if i != j else 0.0
                rate = overlap / dist if dist > 1e-9 else 0.0
                push_x += rate * dx
                push_y += rate * dy
            out[i, 0] += gain * push_x
            out[i, 1] += gain * push_y
    for i in range(n):
        speed = np.sqrt(out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1])
        scale[i] = min(1.0, vmax / max(speed, 1e-12))
        out[i, 0] *= scale[i]
        out[i, 1] *= scale[i]
    return out, scale


def separate_and_saturate_reference(p, u, distance, gain, vmax):
    """:func:`separate_and_saturate_kernel` in numpy."""
    if distance > 0:
        d = p[:, None, :] - p[None, :, :]  # d[i, j] = p_i - p_j
        dist = np.sqrt(np.sum(d * d, axis=2))
        overlap = np.maximum(distance - dist, 0.0)
        np.fill_diagonal(overlap, 0.0)
        if np.any(overlap > 0):
            rate = np.divide(overlap, dist, out=np.zeros_like(dist), where=dist > 1e-9)
            u = u + gain * np.einsum("ij,ijk->ik", rate, d)
    speed = np.sqrt(np.sum(u * u, axis=1))
    scale = np.minimum(1.0, vmax / np.maximum(speed, 1e-12))
    return u * scale[:, None], scale


@kernel
def twist_contact_kernel(
    u, pressing, v_B, h, g_target, g_p, shared, t_W, n_W, near, f, keep, normal, omega_o, c
):
    """Law "twist" for the robots in contact (``RobotController._heading_law``): the
    commands and their pressing part (n, 2) each [m/s], where ``near``; elsewhere ``u``
    and ``pressing`` as given. ``v_B`` the object's velocity at the points ``B`` (n, 2),
    ``h`` the headings (n, 2), ``g_target``/``g_p`` the places and robots (n, 2) [m],
    ``shared`` the team's shared slide (n, 2) [m], ``t_W``/``n_W`` the tangents and outward
    normals, ``f`` the allocated ``[f_t, f_n]`` (n, 2) [N], ``keep`` the keeper's speeds (n,),
    ``normal`` the position term along the normal (n,) [m/s], ``omega_o`` the commanded
    turn rate [rad/s]; ``c`` the constants ``(d, k_v, k_p, TWIST_PLACE_GAIN,
    tan TWIST_PLACE_TILT, TWIST_HEADING_GAIN, TWIST_FADE_SPEED, CONTACT_SLACK)``."""
    d, kv, kp, place_gain, tilt, gain, fade, slack = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    u_out, pressing_out = u.copy(), pressing.copy()
    for i in range(u.shape[0]):
        if not near[i]:
            continue
        tx, ty, zx, zy = t_W[i, 0], t_W[i, 1], -n_W[i, 0], -n_W[i, 1]
        hx, hy = h[i, 0], h[i, 1]
        e_t = ((g_target[i, 0] - g_p[i, 0]) - shared[i, 0]) * tx + (
            (g_target[i, 1] - g_p[i, 1]) - shared[i, 1]
        ) * ty
        vx, vy = v_B[i, 0] - d * omega_o * -hy, v_B[i, 1] - d * omega_o * hx
        limit = np.hypot(vx, vy) * tilt
        tilt_in = min(max(place_gain * e_t, -limit), limit)
        vx, vy = vx + tilt_in * tx, vy + tilt_in * ty
        forward = hx * vx + hy * vy  # the heading servo (heading_servo_kernel)
        across = -hy * vx + hx * vy
        delta = np.arctan(across / (forward if abs(forward) > 1e-12 else 1e-12))
        turn = d * (omega_o + gain * min(1.0, np.hypot(forward, across) / fade) * delta)
        mx, my = forward * hx + turn * -hy, forward * hy + turn * hx
        gap = max(-normal[i], 0.0)
        force = kv * max(f[i, 1], 0.0) + keep[i]
        out = min(max(gap / (kp * slack), 0.0), 1.0)
        speed = pressing[i, 0] * hx + pressing[i, 1] * hy
        ax = (1.0 - out) * speed * hx + out * force * zx
        ay = (1.0 - out) * speed * hy + out * force * zy
        u_out[i, 0], u_out[i, 1] = (mx + gap * zx) + ax, (my + gap * zy) + ay
        pressing_out[i, 0], pressing_out[i, 1] = ax, ay
    return u_out, pressing_out


def twist_contact_reference(
    u, pressing, v_B, h, g_target, g_p, shared, t_W, n_W, near, f, keep, normal, omega_o, c
):
    """:func:`twist_contact_kernel` in numpy."""
    d, kv, kp, place_gain, tilt, gain, fade, slack = c
    z_W = -n_W
    e_t = np.sum((g_target - g_p - shared) * t_W, axis=1)
    h_perp = np.stack([-h[:, 1], h[:, 0]], axis=1)
    v_c = v_B - d * omega_o * h_perp
    limit = np.hypot(v_c[:, 0], v_c[:, 1]) * tilt
    v_c = v_c + np.clip(place_gain * e_t, -limit, limit)[:, None] * t_W
    motion = heading_servo_reference(h, v_c, omega_o, d, gain, fade)
    gap = np.maximum(-normal, 0.0)
    force = kv * np.maximum(f[:, 1], 0.0) + keep
    out = np.clip(gap / (kp * slack), 0.0, 1.0)[:, None]
    speed = np.sum(pressing * h, axis=1)
    along = (1.0 - out) * speed[:, None] * h + out * force[:, None] * z_W
    motion = motion + gap[:, None] * z_W
    return np.where(near[:, None], motion + along, u), np.where(near[:, None], along, pressing)


def shared_slide(along, limit: float) -> float:
    """The part of the robots' place errors ``along`` the object (n,) [m] that every robot
    shares: the one nearest zero when all lie the same way round, else 0; within
    ``+-limit`` [m]. A no-slip team can make a shared slide good only by sliding all
    together, against the orientation loop; law "twist" follows it instead."""
    along = np.asarray(along, dtype=float)
    if len(along) < 2 or not (np.all(along > 0) or np.all(along < 0)):
        return 0.0
    return float(np.clip(along[np.argmin(np.abs(along))], -limit, limit))


@kernel
def shared_frames_kernel(p, pose, p_BR, n_B, t_B, shared_max):
    """The robots against places that follow the team's shared slide (places "shared"
    and "rolling", ``RobotController._geometry``): ``(r_W, target, n_W, t_W, shared,
    off_ray)`` for robots at ``p`` (n, 2, W) [m], the object at ``pose``, the places
    ``p_BR`` and their outward normals ``n_B`` and tangents ``t_B`` (n, 2, B); the shared
    slide is :func:`shared_slide`'s within ``shared_max`` [m]."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    n = p.shape[0]
    r_W, target, n_W, t_W = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    along = np.empty(n)
    for i in range(n):
        r_W[i, 0] = c * p_BR[i, 0] - s * p_BR[i, 1]
        r_W[i, 1] = s * p_BR[i, 0] + c * p_BR[i, 1]
        n_W[i, 0], n_W[i, 1] = c * n_B[i, 0] - s * n_B[i, 1], s * n_B[i, 0] + c * n_B[i, 1]
        t_W[i, 0], t_W[i, 1] = c * t_B[i, 0] - s * t_B[i, 1], s * t_B[i, 0] + c * t_B[i, 1]
        target[i, 0], target[i, 1] = pose[0] + r_W[i, 0], pose[1] + r_W[i, 1]
        along[i] = (p[i, 0] - target[i, 0]) * t_W[i, 0] + (p[i, 1] - target[i, 1]) * t_W[i, 1]
    slide = 0.0
    if n >= 2 and (np.all(along > 0) or np.all(along < 0)):
        nearest = along[np.argmin(np.abs(along))]
        slide = min(max(nearest, -shared_max), shared_max)
    shared, off_ray = np.empty((n, 2)), np.empty(n)
    for i in range(n):
        shared[i, 0], shared[i, 1] = slide * t_W[i, 0], slide * t_W[i, 1]
        target[i, 0] += shared[i, 0]
        target[i, 1] += shared[i, 1]
        ox, oy = p[i, 0] - target[i, 0], p[i, 1] - target[i, 1]
        off_ray[i] = abs(ox * n_W[i, 1] - oy * n_W[i, 0])
    return r_W, target, n_W, t_W, shared, off_ray


def shared_frames_reference(p, pose, p_BR, n_B, t_B, shared_max):
    """:func:`shared_frames_kernel` in numpy."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R_o = np.array([[c, -s], [s, c]])
    r_W = p_BR @ R_o.T
    target = pose[:2] + r_W
    n_W, t_W = n_B @ R_o.T, t_B @ R_o.T
    shared = shared_slide(np.sum((p - target) * t_W, axis=1), shared_max) * t_W
    target = target + shared
    offset = p - target
    return (
        r_W,
        target,
        n_W,
        t_W,
        shared,
        np.abs(offset[:, 0] * n_W[:, 1] - offset[:, 1] * n_W[:, 0]),
    )


@kernel
def twist_feedforward_kernel(task_velocity, twist, r_W, n_W, t_W, f_n, max_speed, max_rate):
    """:func:`~drake_push.systems.robot_controller.twist_feedforward`'s contact velocities
    (n, 2) [m/s] in one pass (the same operations in the same order)."""
    n = r_W.shape[0]
    d0 = twist[0] - task_velocity[0]
    d1 = twist[1] - task_velocity[1]
    d2 = twist[2] - task_velocity[2]
    speed = np.hypot(d0, d1)
    if speed > max_speed:
        d0 *= max_speed / speed
        d1 *= max_speed / speed
    d2 = min(max(d2, -max_rate), max_rate)
    top = 0.0
    for i in range(n):
        top = max(top, max(f_n[i], 0.0))
    out = np.empty((n, 2))
    for i in range(n):
        share = max(f_n[i], 0.0) / top if top > 0.0 else 0.0
        dx = d0 + d2 * -r_W[i, 1]
        dy = d1 + d2 * r_W[i, 0]
        along_n = dx * n_W[i, 0] + dy * n_W[i, 1]
        along_t = dx * t_W[i, 0] + dy * t_W[i, 1]
        vx = task_velocity[0] + task_velocity[2] * -r_W[i, 1]
        vy = task_velocity[1] + task_velocity[2] * r_W[i, 0]
        out[i, 0] = vx + along_n * n_W[i, 0] + share * along_t * t_W[i, 0]
        out[i, 1] = vy + along_n * n_W[i, 1] + share * along_t * t_W[i, 1]
    return out


def twist_feedforward_reference(task_velocity, twist, r_W, n_W, t_W, f_n, max_speed, max_rate):
    """:func:`twist_feedforward_kernel` in numpy (its reference)."""
    task_velocity = np.asarray(task_velocity, float)
    J_r = np.stack([-r_W[:, 1], r_W[:, 0]], axis=1)  # omega x r_i per unit rate
    v_t = task_velocity[:2] + task_velocity[2] * J_r
    d = np.asarray(twist, float) - task_velocity
    speed = np.hypot(d[0], d[1])
    if speed > max_speed:
        d[:2] *= max_speed / speed
    d[2] = min(max(d[2], -max_rate), max_rate)
    dv = d[:2] + d[2] * J_r
    f = np.maximum(np.asarray(f_n, dtype=float), 0.0)
    top = f.max() if f.size else 0.0
    share = f / top if top > 0.0 else np.zeros_like(f)
    along_n = np.sum(dv * n_W, axis=1)
    along_t = np.sum(dv * t_W, axis=1)
    return v_t + along_n[:, None] * n_W + (share * along_t)[:, None] * t_W


@kernel
def commanded_twist_kernel(velocity, desired_pose, pose, gains):
    """:func:`~drake_push.systems.robot_controller.commanded_twist`, ``v_d + K (x_d -
    x_o)`` with the angle's error wrapped to (-pi, pi] (3,) [m/s, m/s, rad/s]."""
    out = np.empty(3)
    for k in range(3):
        e = desired_pose[k] - pose[k]
        if k == 2:  # wrap_angle: np.mod's (Python's) remainder, -pi taken as pi
            e = (e + np.pi) % (2 * np.pi) - np.pi
            if e == -np.pi:
                e = np.pi
        out[k] = velocity[k] + gains[k] * e
    return out


def commanded_twist_reference(velocity, desired_pose, pose, gains):
    """:func:`commanded_twist_kernel` in numpy."""
    error = np.asarray(desired_pose, dtype=float) - np.asarray(pose, dtype=float)
    wrapped = np.mod(error[2] + np.pi, 2 * np.pi) - np.pi
    error[2] = np.pi if wrapped == -np.pi else wrapped
    return np.asarray(velocity, dtype=float) + np.asarray(gains, dtype=float) * error


@kernel
def plan_frames_kernel(p, pose, p_BR, n_B, t_B):
    """The robots at ``p`` (n, 2) [m] against the places ``p_BR`` (n, 2, B) of an object
    at ``pose``: ``(r_W, target, n_W, t_W, off_ray)``, each place relative to the
    object's origin, the places, their outward normals and tangents (n, 2 each, W) and
    each robot's distance from its place's normal ray (n,) [m]
    (``RobotController._geometry`` at the plan's places)."""
    n = p.shape[0]
    c, s = np.cos(pose[2]), np.sin(pose[2])
    r_W, target = np.empty((n, 2)), np.empty((n, 2))
    n_W, t_W, off_ray = np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
    for i in range(n):
        r_W[i, 0] = c * p_BR[i, 0] - s * p_BR[i, 1]
        r_W[i, 1] = s * p_BR[i, 0] + c * p_BR[i, 1]
        n_W[i, 0] = c * n_B[i, 0] - s * n_B[i, 1]
        n_W[i, 1] = s * n_B[i, 0] + c * n_B[i, 1]
        t_W[i, 0] = c * t_B[i, 0] - s * t_B[i, 1]
        t_W[i, 1] = s * t_B[i, 0] + c * t_B[i, 1]
        target[i, 0] = pose[0] + r_W[i, 0]
        target[i, 1] = pose[1] + r_W[i, 1]
        ox, oy = p[i, 0] - target[i, 0], p[i, 1] - target[i, 1]
        off_ray[i] = abs(ox * n_W[i, 1] - oy * n_W[i, 0])
    return r_W, target, n_W, t_W, off_ray


def plan_frames_reference(p, pose, p_BR, n_B, t_B):
    """:func:`plan_frames_kernel` in numpy."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R_o = np.array([[c, -s], [s, c]])
    r_W = p_BR @ R_o.T
    target = pose[:2] + r_W
    n_W, t_W = n_B @ R_o.T, t_B @ R_o.T
    offset = p - target
    off_ray = np.abs(offset[:, 0] * n_W[:, 1] - offset[:, 1] * n_W[:, 0])
    return r_W, target, n_W, t_W, off_ray


@kernel
def funnel_kernel(p, target, n_W, off_ray, kp, funnel, standoff):
    """The position term of every law (n, 2) [m/s]: ``K_PR (p*_i + s_i n_i - p_i)``, the
    target moved out along the normal by ``s_i = clip(2 (off_ray_i - FUNNEL), 0,
    standoff)``, so a robot off its ray heads out along it first (the approach funnel)."""
    n = p.shape[0]
    u = np.empty((n, 2))
    for i in range(n):
        s = min(max(2.0 * (off_ray[i] - funnel), 0.0), standoff)
        u[i, 0] = kp * (target[i, 0] + s * n_W[i, 0] - p[i, 0])
        u[i, 1] = kp * (target[i, 1] + s * n_W[i, 1] - p[i, 1])
    return u


@kernel
def press_kernel(u, pressing, i, outward, v_c, f, t_W, n_W, keep, kv):
    """Robot ``i``'s push terms, in place: ``u_i += -outward n_i + v_ci + K_VR R_o R_ci
    f_i`` and ``pressing_i = K_VR R_o R_ci f_i - w_i n_i`` (``f_i = [f_t, f_n]`` in the
    contact frame ``[t_i, -n_i]``, ``outward`` the normal speed it does not push with,
    ``keep`` the keeper's ``w_i``)."""
    fx = t_W[i, 0] * f[i, 0] - n_W[i, 0] * f[i, 1]  # R_o R_BC f
    fy = t_W[i, 1] * f[i, 0] - n_W[i, 1] * f[i, 1]
    u[i, 0] = u[i, 0] - outward * n_W[i, 0] + v_c[i, 0] + kv * fx
    u[i, 1] = u[i, 1] - outward * n_W[i, 1] + v_c[i, 1] + kv * fy
    pressing[i, 0] = kv * fx - keep * n_W[i, 0]
    pressing[i, 1] = kv * fy - keep * n_W[i, 1]


@kernel
def saturate_with_pressing_kernel(p, u, pressing, distance, gain, vmax):
    """:func:`separate_and_saturate_kernel` of the commands ``u``, and their pressing
    parts scaled by the same factor (each robot's): ``(u', pressing')``."""
    u, scale = separate_and_saturate_kernel(p, u, distance, gain, vmax)
    out = pressing.copy()
    for i in range(u.shape[0]):
        out[i, 0] *= scale[i]
        out[i, 1] *= scale[i]
    return u, out


@kernel
def centre_commands_kernel(
    p, target, r_W, n_W, t_W, off_ray, near, push, velocity, task_velocity, f, keep, c
):
    """Law "centre" (holonomic robots; ``RobotController._commands_and_pressing``): the
    saturated commands and their pressing part (n, 2) each [m/s]. ``near`` the robots at
    their contacts (n,), ``push`` whether the task runs, ``velocity`` the object's twist
    the contact velocities come from (the commanded one with the twist feed-forward,
    else the task's), ``task_velocity`` the task's, ``f`` the allocated ``[f_t, f_n]``
    (n, 2) [N], ``keep`` the keeper's speeds (n,) [m/s]; ``c`` the constants ``(K_PR,
    K_VR, standoff, FUNNEL, twist feed-forward 0/1, TWIST_CORRECTION_SPEED,
    TWIST_CORRECTION_RATE, separation distance, SEPARATION_GAIN, max_speed)``."""
    kp, kv, standoff, funnel, twist_ff = c[0], c[1], c[2], c[3], c[4] > 0.5
    n = p.shape[0]
    u, pressing = funnel_kernel(p, target, n_W, off_ray, kp, funnel, standoff), np.zeros((n, 2))
    if push:
        if twist_ff:
            v_c = twist_feedforward_kernel(
                task_velocity, velocity, r_W, n_W, t_W, f[:, 1], c[5], c[6]
            )
        else:
            v_c = np.empty((n, 2))
            for i in range(n):
                v_c[i, 0] = velocity[0] + velocity[2] * -r_W[i, 1]
                v_c[i, 1] = velocity[1] + velocity[2] * r_W[i, 0]
        for i in range(n):
            normal = u[i, 0] * n_W[i, 0] + u[i, 1] * n_W[i, 1]
            outward = max(normal, 0.0) * (1.0 if near[i] else 0.0) + keep[i]
            press_kernel(u, pressing, i, outward, v_c, f, t_W, n_W, keep[i], kv)
    return saturate_with_pressing_kernel(p, u, pressing, c[7], c[8], c[9])


@kernel
def keep_kernel(keep, commands, velocities, n_W, active, target, c):
    """One tick of the contact keeper (``robot_controller.keep_update`` on the actuators'
    forces ``robot_controller.actuator_forces`` along the inward normals ``-n_W``),
    (n,) [m/s]: ``commands`` and ``velocities`` are the robots' last commands and
    velocities (2n,) [m/s], ``target`` the force to keep [N]; ``c`` the constants
    ``(rate [1/s], k_d [N s/m], dt [s], KEEP_MAX_SPEED [m/s])``."""
    rate, damping, dt, top = c[0], c[1], c[2], c[3]
    n = n_W.shape[0]
    out = np.zeros(n)
    for i in range(n):
        if not active[i]:
            continue
        fx = damping * (commands[2 * i] - velocities[2 * i])
        fy = damping * (commands[2 * i + 1] - velocities[2 * i + 1])
        press = -(fx * n_W[i, 0] + fy * n_W[i, 1])
        w = keep[i] + dt * rate * (target - press) / damping
        out[i] = min(max(w, 0.0), top)
    return out


@kernel
def twist_commands_kernel(
    p, target, r_W, n_W, t_W, off_ray, near, shared, push, velocity, f, keep, headings, lean, c
):
    """Law "twist" (differential robots; ``RobotController._commands_and_pressing``): the
    saturated commands and their pressing part (n, 2) each [m/s], in the contact frames
    ``t_W``, ``n_W`` (the rolled places', or the plan's rotated into W). ``near`` the
    robots at their contacts (n,), ``shared`` the team's shared slide (n, 2) [m], ``push``
    whether the task runs, ``velocity`` the commanded twist, ``f`` the allocated ``[f_t,
    f_n]`` (n, 2) [N], ``keep`` the keeper's speeds (n,) [m/s], ``headings`` (n,) [rad],
    ``lean`` the lean's velocities added to the places' (n, 2) [m/s] (module ``lean``; 0
    where off); ``c`` the constants ``(K_PR, K_VR, standoff, FUNNEL, separation distance,
    SEPARATION_GAIN, max_speed)`` followed by :func:`twist_contact_kernel`'s eight."""
    kp, kv, standoff, funnel = c[0], c[1], c[2], c[3]
    n = p.shape[0]
    u, pressing = funnel_kernel(p, target, n_W, off_ray, kp, funnel, standoff), np.zeros((n, 2))
    if push:
        normal = np.empty(n)
        h = np.empty((n, 2))
        v_c = np.empty((n, 2))
        for i in range(n):
            normal[i] = u[i, 0] * n_W[i, 0] + u[i, 1] * n_W[i, 1]
            at = 1.0 if near[i] else 0.0
            outward = max(normal[i], 0.0) * at + keep[i]
            # in contact no tangential position term: only the normal part is kept
            u[i, 0] = u[i, 0] - (u[i, 0] - normal[i] * n_W[i, 0]) * at
            u[i, 1] = u[i, 1] - (u[i, 1] - normal[i] * n_W[i, 1]) * at
            h[i, 0], h[i, 1] = np.cos(headings[i]), np.sin(headings[i])
            # the object's velocity at the linearised point B = p + d h
            bx = p[i, 0] - target[i, 0] + r_W[i, 0] + c[7] * h[i, 0]
            by = p[i, 1] - target[i, 1] + r_W[i, 1] + c[7] * h[i, 1]
            v_c[i, 0] = velocity[0] + velocity[2] * -by + lean[i, 0]
            v_c[i, 1] = velocity[1] + velocity[2] * bx + lean[i, 1]
            press_kernel(u, pressing, i, outward, v_c, f, t_W, n_W, keep[i], kv)
        u, pressing = twist_contact_kernel(
            u,
            pressing,
            v_c,
            h,
            target,
            p,
            shared,
            t_W,
            n_W,
            near,
            f,
            keep,
            normal,
            velocity[2],
            c[7:15],
        )
    return saturate_with_pressing_kernel(p, u, pressing, c[4], c[5], c[6])

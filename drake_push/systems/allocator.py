"""Contact-force allocation QP (paper eq. 12-14, SPEC section 5)."""

from __future__ import annotations

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions
from pydrake.systems.framework import LeafSystem
from scipy.optimize import nnls

from drake_push.errors import ConfigError
from drake_push.jit import kernel
from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.grasp import grasp_matrix
from drake_push.scenario import QP_SOLVERS

NNLS_MAX_ITERATIONS = 200  # Lawson-Hanson's active-set iterations (2n variables: ~2n) [-]
# an interior-point solution's entry this close to its bound (relative) is taken as on it
REFINE_ACTIVE_TOLERANCE = 1e-6


@kernel
def _passive_solve(A, b, passive):
    """The least-squares solution of ``A[:, P] s = b`` on the passive set ``P`` (0 off
    it), by Householder QR (as Lawson and Hanson's, on a handful of columns)."""
    m, n = A.shape
    columns = np.flatnonzero(passive)
    k = len(columns)
    R = np.empty((m, k))
    for c in range(k):
        R[:, c] = A[:, columns[c]]
    y = b.copy()
    for c in range(k):  # reflect column c onto e_c, applying each reflection to y too
        norm = 0.0
        for r in range(c, m):
            norm += R[r, c] * R[r, c]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -norm if R[c, c] >= 0.0 else norm
        v = R[c:, c].copy()
        v[0] -= alpha
        vv = 0.0
        for r in range(m - c):
            vv += v[r] * v[r]
        if vv == 0.0:
            continue
        for j in range(c, k):
            dot = 0.0
            for r in range(m - c):
                dot += v[r] * R[c + r, j]
            f = 2.0 * dot / vv
            for r in range(m - c):
                R[c + r, j] -= f * v[r]
        dot = 0.0
        for r in range(m - c):
            dot += v[r] * y[c + r]
        f = 2.0 * dot / vv
        for r in range(m - c):
            y[c + r] -= f * v[r]
    s_P = np.zeros(k)
    for c in range(k - 1, -1, -1):  # back-substitution R s = Q^T b
        total = y[c]
        for j in range(c + 1, k):
            total -= R[c, j] * s_P[j]
        s_P[c] = total / R[c, c] if R[c, c] != 0.0 else 0.0
    s = np.zeros(n)
    for c in range(k):
        s[columns[c]] = s_P[c]
    return s


@kernel
def nnls_from(A, b, maxiter, x0):
    """``min |A x - b|`` s.t. ``x >= 0`` by Lawson and Hanson's active-set method (the
    algorithm of ``scipy.optimize.nnls``, the tests' reference), compiled
    (:mod:`drake_push.jit`), started from ``x0 >= 0``: its positive entries are the
    first passive set (``x0 = 0``: the textbook start). ``(x, converged, solves)``;
    ``maxiter`` bounds the passive-set solves. The result is the exact optimum from any
    start; from an interior-point solver's solution, whose positive entries are mostly
    the optimum's passive set already, one solve often finishes it
    (:func:`refine_to_optimum`)."""
    m, n = A.shape
    tol = 10.0 * 2.220446049250313e-16 * np.abs(A).sum(axis=0).max() * max(m, n)
    x = np.zeros(n)
    passive = np.zeros(n, np.bool_)
    for i in range(n):
        if x0[i] > 0.0:
            x[i] = x0[i]
            passive[i] = True
    solves = 0
    while True:
        while True:  # x to the least-squares solution on the passive set, staying >= 0
            solves += 1
            if solves > maxiter:
                return x, False, solves - 1
            s = _passive_solve(A, b, passive)
            alpha = 2.0  # the step to the first variable that would turn negative
            for i in range(n):
                if passive[i] and s[i] <= 0.0:
                    alpha = min(alpha, x[i] / (x[i] - s[i]))
            if alpha == 2.0:
                x = s
                break
            for i in range(n):
                x[i] += alpha * (s[i] - x[i])
                if passive[i] and x[i] <= tol:
                    passive[i] = False
                    x[i] = 0.0
        w = A.T @ (b - A @ x)
        j = -1
        best = tol
        for i in range(n):  # the most promising variable enters the passive set
            if not passive[i] and w[i] > best:
                best = w[i]
                j = i
        if j < 0:
            return x, True, solves
        passive[j] = True


@kernel
def nnls_kernel(A, b, maxiter):
    """:func:`nnls_from` from ``x = 0``: ``(x, converged)``; ``maxiter`` bounds the
    passive-set solves after the first (of the empty set)."""
    x, converged, _ = nnls_from(A, b, maxiter + 1, np.zeros(A.shape[1]))
    return x, converged


@kernel
def refine_to_optimum(A, b, mu, maxiter):
    """The exact optimum of ``min |A x - b|`` s.t. ``x >= 0`` from an interior-point
    solver's ``mu`` (accurate to its tolerance): :func:`nnls_from` started at ``mu``
    with the entries within ``REFINE_ACTIVE_TOLERANCE`` (relative) of the bound put on
    it. ``(x, converged, solves)``: one solve where the solver's active set is the
    optimum's."""
    x0 = mu.copy()
    floor = REFINE_ACTIVE_TOLERANCE * max(1.0, np.abs(mu).max())
    for i in range(len(x0)):
        if x0[i] <= floor:
            x0[i] = 0.0
    return nnls_from(A, b, maxiter, x0)


@kernel
def _allocation_rhs(offset, F_od):
    """The least-squares right-hand side ``[F_od; 0] - offset`` (the class docstring)."""
    rhs = -offset.copy()
    for k in range(3):
        rhs[k] += F_od[k]
    return rhs


@kernel
def nnls_allocation(stacked, offset, F_od, lower_bound, maxiter):
    """One tick of :class:`AllocationQP`'s ``nnls`` path (its docstring):
    ``(Lambda, success)``."""
    m = stacked.shape[1]
    mu, ok = nnls_kernel(stacked, _allocation_rhs(offset, F_od), maxiter)
    lam = mu + lower_bound
    for i in range(m):
        ok = ok and np.isfinite(lam[i])
    return lam, ok


@kernel
def refined_allocation(stacked, offset, F_od, lam, lower_bound, maxiter):
    """The program's ``Lambda`` (a solver's) refined to the exact optimum
    (:func:`refine_to_optimum`): ``(Lambda, converged, solves)``."""
    rhs = _allocation_rhs(offset, F_od)
    mu, converged, solves = refine_to_optimum(stacked, rhs, lam - lower_bound, maxiter)
    return mu + lower_bound, converged, solves


def filtered_torque_demand(tau, slow, w2: float) -> float:
    """The torque demand [N m] the motion-weighted QP is solved for where its weight acts
    on the slow part of the demand alone (``weight_filter`` > 0):

        tau_w = slow + (tau - slow) / w_theta^2,

    so that ``w_theta^2 |tau_w - G_tau F|^2`` is ``|tau - G_tau F|^2 + (w_theta^2 - 1)
    |slow - G_tau F|^2`` up to a constant: the demand's fast part (the estimate's noise)
    is weighed as the paper's QP weighs it, its low-passed part ``slow`` by the turn it
    leaves (:func:`~drake_push.systems.gains.allocation_weight`). ``slow = tau`` gives
    ``tau`` itself: the weight on the raw demand."""
    return slow + (tau - slow) / w2


class AllocationQP:
    """``min 1/2 |F_od - A Lambda|^2 + 1/2 rho |Lambda|^2`` s.t. ``Lambda >= lb``, with
    ``A = G(Theta*) Fhat`` (3 x 2n), built once in a ``MathematicalProgram``; each
    :meth:`solve` only updates the linear cost term in place (``UpdateCoefficients``).

    The program is solved by Clarabel (the default, ``controller.allocator_solver``) or
    OSQP, and the solver's solution is then refined to the program's exact optimum: the
    program is the non-negative least-squares problem in ``mu = Lambda - lb`` with cost
    ``1/2 |[A; sqrt(rho) I] mu - [F_od - A lb; -sqrt(rho) lb]|^2``, and Lawson and
    Hanson's active-set method started from the solver's solution
    (:func:`refine_to_optimum`) finishes in one least-squares solve where the solver's
    active set is the optimum's (``refinements`` counts those and the others). So every
    solver returns the same ``Lambda`` (bit for bit where the active sets agree, which
    ``benchmarks/bench_allocator.py`` and the tests check), whatever its tolerance.
    ``solver="nnls"`` runs the active-set method alone, from zero
    (:func:`nnls_allocation`): the exact reference, in a few microseconds against the
    program's tens; :meth:`solve_reference` is that step with ``scipy.optimize.nnls``,
    the tests' independent reference.

    Args:
        A: the 3 x 2n matrix ``G Fhat``.
        rho: the regularisation weight.
        solver: ``"clarabel"``, ``"osqp"`` or ``"nnls"``.
        lower_bound: ``Lambda >= lower_bound`` (0 in the paper; a small positive value
            keeps every robot pressing lightly, see ``controller.preload``).
    """

    def __init__(
        self, A: np.ndarray, rho: float, solver: str = "clarabel", *, lower_bound: float = 0.0
    ):
        self.A = np.asarray(A, dtype=float)
        self.lower_bound, self.rho = lower_bound, rho
        m = self.A.shape[1]
        self.prog = MathematicalProgram()
        self.lam = self.prog.NewContinuousVariables(m, "lambda")
        self._rho_eye, self._lower = rho * np.eye(m), np.full(m, lower_bound)
        self._Q = self.A.T @ self.A + self._rho_eye
        self._cost = self.prog.AddQuadraticCost(self._Q, np.zeros(m), self.lam, is_convex=True)
        self.prog.AddBoundingBoxConstraint(lower_bound, np.inf, self.lam)
        self.options = SolverOptions()
        if solver == "clarabel":
            self.solver = ClarabelSolver()
            # Clarabel's own default tolerances: the refinement makes the result exact
            for key, value in (("tol_gap_abs", 1e-8), ("tol_gap_rel", 1e-8), ("tol_feas", 1e-8)):
                self.options.SetOption(self.solver.solver_id(), key, value)
        elif solver == "osqp":
            self.solver = OsqpSolver()
            for key, value in (
                ("eps_abs", 1e-10),
                ("eps_rel", 1e-10),
                ("max_iter", 20000),
                ("polishing", 0),
            ):
                self.options.SetOption(self.solver.solver_id(), key, value)
        elif solver == "nnls":
            self.solver = None
        else:
            raise ConfigError(
                "controller.allocator_solver",
                f"must be one of {', '.join(QP_SOLVERS)}, got '{solver}'",
            )
        self.solver_name = solver
        # the same program as a least-squares problem in mu = Lambda - lb (class docstring)
        self._stacked = np.vstack([self.A, np.sqrt(rho) * np.eye(m)])
        self._offset = np.concatenate(
            [self.A @ np.full(m, lower_bound), np.full(m, np.sqrt(rho) * lower_bound)]
        )
        # program solves whose active set was the optimum's (one solve), and the others
        self.refinements = [0, 0]

    def update_matrix(self, A: np.ndarray) -> None:
        """Replaces ``A`` (the same shape) in place: the next :meth:`solve` is of the
        program with the new matrix (nothing is built again)."""
        A = np.asarray(A, dtype=float)
        if A.shape != self.A.shape:
            raise ValueError(f"A must be {self.A.shape}, got {A.shape}")
        self.A = A
        self._Q = A.T @ A + self._rho_eye
        self._stacked[:3] = A
        self._offset[:3] = A @ self._lower

    def solve(self, F_od: np.ndarray):
        """Returns ``(Lambda, success, status)``."""
        if self.solver is None:
            lam, ok = nnls_allocation(
                self._stacked, self._offset, F_od, self.lower_bound, NNLS_MAX_ITERATIONS
            )
            return lam, ok, "nnls" if ok else "nnls: iteration limit"
        return self._solve_program(F_od)

    def solve_reference(self, F_od: np.ndarray):
        """:meth:`solve` with ``scipy.optimize.nnls`` for the ``nnls`` path."""
        if self.solver is None:
            rhs = np.concatenate([F_od, np.zeros(self.A.shape[1])]) - self._offset
            try:
                mu, _ = nnls(self._stacked, rhs, maxiter=NNLS_MAX_ITERATIONS)
            except RuntimeError as error:  # iteration limit (scipy < 1.12 raises)
                return np.full(self.A.shape[1], self.lower_bound), False, str(error)
            lam = mu + self.lower_bound
            return lam, bool(np.all(np.isfinite(lam))), "nnls"
        return self._solve_program(F_od)

    def _solve_program(self, F_od: np.ndarray):
        self._cost.evaluator().UpdateCoefficients(self._Q, -self.A.T @ F_od)
        result = self.solver.Solve(self.prog, None, self.options)
        lam = np.maximum(result.GetSolution(self.lam), self.lower_bound)
        ok = result.is_success() and bool(np.all(np.isfinite(lam)))
        status = result.get_solution_result().name
        if ok:  # from the solver's solution to the exact optimum
            exact, refined, solves = refined_allocation(
                self._stacked, self._offset, F_od, lam, self.lower_bound, NNLS_MAX_ITERATIONS
            )
            self.refinements[0 if solves <= 1 else 1] += 1
            if refined:
                lam = exact
            else:  # the iteration limit: the solver's own solution stands
                status += " (not refined: iteration limit)"
        return lam, ok, status


class ContactForceAllocator(LeafSystem):
    """Splits the desired body wrench into friction-cone contact forces (eq. 12-14).

    .. pydrake_system::

        name: ContactForceAllocator
        input_ports:
        - desired_body_wrench
        output_ports:
        - contact_forces
        - cone_coefficients
        - wrench_residual
        - allocator_failures

    Every ``period`` seconds a discrete update solves :class:`AllocationQP` for the
    input ``F_od`` (B frame [N, N, N m]) and stores ``Lambda``. ``contact_forces`` is
    ``F_c = Fhat Lambda``, per robot ``[f_t, f_n]`` in its contact frame C_i [N];
    ``wrench_residual`` is ``F_od - G F_c`` (B) of the last solve. A failed solve keeps
    the previous ``Lambda`` and increments ``allocator_failures``. With
    ``min_normal_force`` > 0 every ``lambda`` is bounded below so that each robot keeps
    at least that normal force (a contact preload; the paper's bound is 0). With
    ``weight`` ``W`` (3 x 3) the residual is measured as ``W (F_od - G F_c)``: the QP is
    solved for ``W F_od`` and ``W G`` (``controller.allocator_weight``,
    :func:`~drake_push.systems.gains.allocation_weight`, from the plan's contacts; kept
    when the contacts change); ``wrench_residual`` stays unweighted. With
    ``weight_filter`` > 0 [s] the weight acts on the torque demand low-passed over that
    time (first order; the state starts at the first demand) and the rest of the demand
    is weighed as without a weight (:func:`filtered_torque_demand`): noisy poses reach
    the wrench law's torque, and a weight on the raw demand had the robots' forces chase
    that noise (``controller.allocator_weight_filter``).

    Contacts that change (``contacts_model = (shape, robot_radius, mu)`` given): the
    contacts come from the ``contact_angles`` input (NaN: a lost robot) and the optional
    ``working_robots`` input (0: a lost robot), the supervisor's after a robot loss or
    the robot law's ``places_in_use`` for places that roll. When the working robots
    change, ``G`` and the QP are built again for them alone (once per change); when only
    their angles change, the QP's matrix is replaced in place
    (:meth:`AllocationQP.update_matrix`). A lost robot's force is 0.
    """

    def __init__(
        self,
        G: np.ndarray,
        Fhat: np.ndarray,
        *,
        period: float,
        rho: float,
        solver: str = "clarabel",
        min_normal_force: float = 0.0,
        contacts_model=None,
        theta=None,
        weight=None,
        weight_filter: float = 0.0,
    ):
        super().__init__()
        self._G, self._Fhat = np.asarray(G), np.asarray(Fhat)
        self._W = None if weight is None else np.asarray(weight, dtype=float)
        if self._W is not None and self._W.shape != (3, 3):
            raise ValueError(f"weight must be 3 x 3, got {self._W.shape}")
        if not (np.isfinite(weight_filter) and weight_filter >= 0.0):
            raise ValueError(f"weight_filter must be >= 0 [s], got {weight_filter}")
        # the low-passed torque demand's step share and w_theta^2 (None: the raw demand)
        self._torque_filter = None
        if self._W is not None and weight_filter > 0.0:
            self._torque_filter = (min(1.0, period / weight_filter), float(self._W[2, 2]) ** 2)
        # both cone edges of a robot at lambda_min give a normal force 2 lambda_min cos(alpha)
        lower = min_normal_force / (2.0 * float(self._Fhat[1, 0]))
        self.qp = AllocationQP(self._weighted(self._G @ self._Fhat), rho, solver, lower_bound=lower)
        self._qp_args = (rho, solver, lower)
        self._contacts_model = contacts_model
        self._contacts_key = None if theta is None else np.asarray(theta, dtype=float).tobytes()
        m = self._Fhat.shape[1]
        self._columns = np.arange(m)  # the Lambda entries the QP sets
        # the working robots the QP is built for: their mask's bytes, indices and cones
        self._working_key = np.ones(m // 2, dtype=bool).tobytes()
        self._working_set = (np.arange(m // 2), self._Fhat)
        self._input = self.DeclareVectorInputPort("desired_body_wrench", 3)
        self._angles = self.DeclareVectorInputPort("contact_angles", m // 2)
        self._working = self.DeclareVectorInputPort("working_robots", m // 2)
        self._lam_state = self.DeclareDiscreteState(m)
        self._forces_state = self.DeclareDiscreteState(m)  # F_c = Fhat Lambda
        self._residual_state = self.DeclareDiscreteState(3)
        self._failures_state = self.DeclareDiscreteState(1)
        if self._torque_filter is not None:  # the low-passed torque demand [N m] (NaN: none)
            self._torque_state = self.DeclareDiscreteState(np.array([np.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._forces_output = self.DeclareStateOutputPort("contact_forces", self._forces_state)
        self._lam_output = self.DeclareStateOutputPort("cone_coefficients", self._lam_state)
        self._residual_output = self.DeclareStateOutputPort("wrench_residual", self._residual_state)
        self._failures_output = self.DeclareStateOutputPort(
            "allocator_failures", self._failures_state
        )

    def _filtered_demand(self, context, discrete_state, F_od: np.ndarray) -> np.ndarray:
        """``F_od`` with its torque replaced by the blend of :func:`filtered_torque_demand`
        (``weight_filter`` > 0), the low-pass advanced by one tick."""
        share, w2 = self._torque_filter
        slow = context.get_discrete_state(self._torque_state).get_value()[0]
        slow = F_od[2] if not np.isfinite(slow) else slow + share * (F_od[2] - slow)
        discrete_state.set_value(self._torque_state, [slow])
        return np.array([F_od[0], F_od[1], filtered_torque_demand(F_od[2], slow, w2)])

    def _weighted(self, M: np.ndarray) -> np.ndarray:
        """``W M`` (``M`` itself without a weight)."""
        return M if self._W is None else self._W @ M

    def get_desired_body_wrench_input_port(self):
        return self._input

    def get_contact_forces_output_port(self):
        return self._forces_output

    def get_cone_coefficients_output_port(self):
        return self._lam_output

    def get_contact_angles_input_port(self):
        return self._angles

    def get_working_robots_input_port(self):
        return self._working

    @property
    def weighs_motion(self) -> bool:
        """Whether the residual is measured in the object's motion (a ``weight`` was given:
        ``controller.allocator_weight`` ``motion``, or ``auto`` where it chose it)."""
        return self._W is not None

    def _use_contacts(self, context) -> None:
        """Re-builds G and the QP for the working robots when the contacts change (``Fhat``,
        the same cone for every robot, stays)."""
        angles = self._angles.Eval(context)
        key = angles.tobytes()
        if key == self._contacts_key:
            return
        shape, radius, mu = self._contacts_model
        working = np.isfinite(angles)
        if self._working.HasValue(context):
            working &= self._working.Eval(context) > 0.5
        same_robots = working.tobytes() == self._working_key
        if not same_robots:
            self._working_key = working.tobytes()
            working = np.flatnonzero(working)
            self._columns = np.ravel([2 * working, 2 * working + 1], order="F")
            self._working_set = (working, self._Fhat[np.ix_(self._columns, self._columns)])
        working, Fhat = self._working_set
        G = grasp_matrix(shape.contact(angles[working], radius))
        n = len(angles)
        if len(working) == n:
            self._G = G
        else:
            self._G = np.zeros((3, 2 * n))
            self._G[:, self._columns] = G
        if same_robots:
            self.qp.update_matrix(self._weighted(G @ Fhat))  # new places
        else:
            rho, solver, lower = self._qp_args
            Fhat = friction_cone_matrix(mu, len(working))
            self.qp = AllocationQP(self._weighted(G @ Fhat), rho, solver, lower_bound=lower)
        self._contacts_key = key

    def get_wrench_residual_output_port(self):
        return self._residual_output

    def get_allocator_failures_output_port(self):
        return self._failures_output

    def _update(self, context, discrete_state):
        if self._contacts_model is not None:
            self._use_contacts(context)
        F_od = self._input.Eval(context)
        finite = bool(np.all(np.isfinite(F_od)))
        target = F_od
        if finite and self._torque_filter is not None:
            target = self._filtered_demand(context, discrete_state, F_od)
        lam, ok, _ = self.qp.solve(self._weighted(target)) if finite else (None, False, "nan")
        if ok and len(lam) < self._Fhat.shape[1]:  # lost robots: Lambda = 0
            full = np.zeros(self._Fhat.shape[1])
            full[self._columns] = lam
            lam = full
        if ok:
            discrete_state.set_value(self._lam_state, lam)
        else:  # keep the last Lambda (of the working robots only, after a change)
            last = context.get_discrete_state(self._lam_state).get_value()
            lam = np.zeros_like(last)
            lam[self._columns] = last[self._columns]
            failures = context.get_discrete_state(self._failures_state).get_value()
            discrete_state.set_value(self._failures_state, failures + 1)
        forces = self._Fhat @ lam
        discrete_state.set_value(self._forces_state, forces)
        if finite:
            discrete_state.set_value(self._residual_state, F_od - self._G @ forces)

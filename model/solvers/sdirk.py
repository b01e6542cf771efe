"""L-stable ESDIRK 3(2) with simplified Newton on a sparse LU, for stiff lines and nets.

Method: ESDIRK3(2)4L[2]SA, the implicit part of ARK3(2)4L[2]SA of C. A. Kennedy, M. H.
Carpenter, "Additive Runge-Kutta schemes for convection-diffusion-reaction equations",
Appl. Numer. Math. 44 (2003) 139-181, table of ARK3(2)4L[2]SA (also ARKODE's
``ARK324L2SA_DIRK_4_2_3``). 4 stages, the first explicit (= FSAL derivative), diagonal
gamma = 0.4358665215, stiffly accurate (x_new is the last stage) and L-stable: axial line modes
with omega*h >> 1 (omega ~ 1e3 rad/s, h ~ 0.1 s) are damped, not resolved. Order 3, embedded 2.

The module is longer than 400 lines because the step, its Newton iteration and the rules that
reuse J and bound h share one state (saved bitwise by ``get_state``); split across modules, that
state would have to cross module borders.

Linear algebra: all implicit stages share M = I - h*gamma*J, so M is factored once per step size
(``scipy.sparse.linalg.splu``) and reused for every stage and Newton iteration; J is kept across
steps until Newton converges slowly with it (rate > ``jac_rate``: the rate of the J in use, so a
J re-evaluated inside a step, below, that then converges fast is kept for the next steps), h
drifts by more than ``jac_h_ratio`` from the h at which J was taken, or the discrete state
changes. On Newton failure with a J from an earlier step, J is re-evaluated at the step start
and the same h tried again; otherwise h is halved. When the problem describes its
Jacobian as a chain with leaves (``linear_layout``: a longline's main-line nodes with bodies,
point masses and block sliders hanging off them) M is factored by :class:`VelocityTreeLU`
(the kinematic rows eliminated, the velocity half by the block tree; 2x cheaper factorizations,
benchmarks/README.md), or where its Jacobian does not fit that by :class:`BlockTreeLU`
(leaves eliminated in batch, banded LU on the chain); when it describes its state as
positions and velocities (``second_order_layout``, a net's knots) by :class:`SecondOrderLU` on
the velocity half; otherwise by SuperLU (their costs: ``benchmarks/results/``).

Stale Jacobian on very stiff lines (benchmarks/README.md): simplified Newton with J
frozen at the step start contracts only while (h gamma)^2 (k/m) (v h / L) < ~1, k/m the axial
stiffness over the node mass, v h / L the rotation of a segment over the step (the axial
stiffness k t t^T turns with the segment); on the Cascapedia line that alone held steps far
below the wave's time scale. So when a
stage's Newton diverges or converges too slowly, J is re-evaluated at the last iterate and M
refactored, up to ``newton_refresh`` times per step attempt (default 6), before the attempt is
rejected and h halved (the retry starts from a Jacobian at the step start; its effect on
Cascapedia is in benchmarks/README.md, and tests/test_solvers.py StiffRotor shows the mechanism
against a closed form).

Step bound after a Newton failure: where Newton, not the error, limits h (the sock lines
snatching taut/slack at Cascapedia's wave crests, the error estimate far below tolerance), the
error controller would grow h back by up to ``MAX_FACTOR`` after the halved step succeeds, and
Newton would fail again: a reject-halve-regrow cycle costing a rejected attempt (and up to
``newton_refresh`` Jacobians) every few steps. So a halving for Newton also bounds the following
steps by the halved h; the bound grows by ``newton_growth`` (default 1.1) after each step Newton
took easily (no refresh, rate <= ``jac_rate``) and stays put otherwise (``newton_growth`` inf:
no bound). tests/test_solvers_newton.py holds the rule to closed forms.

Predictor: Newton starts each stage from the last stage value ("stage") or from the extrapolation
with the previous stage slope ("slope"). Where short tension-only lines snatch (a longline's
sock lines) Newton started from the extrapolation needs more Jacobian refreshes and rejections;
on a net it saves iterations. So
"auto" takes "stage" for problems with a ``linear_layout`` (longlines), "slope" otherwise
(measured: benchmarks/README.md).

Equal steps: the way to each ``advance`` target is split into equal steps <= the proposed h, so
one factorization of M serves the whole interval (a clipped last step would need two).

Error control: the embedded difference is filtered with M^{-1} (Shampine; Hairer & Wanner,
Solving ODEs II, sec. IV.8), which leaves non-stiff components unchanged and damps stiff ones,
so that fast, well-damped modes do not force steps ~1/omega.

Fixed-step mode (``fixed_step=h`` [s]): the interval to each ``advance`` target is split into
equal steps <= h with no error rejection (Newton failures still halve internally). Global error
is O(h^3); on an undamped oscillator of angular frequency w [rad/s] it is mostly numerical
damping, a relative amplitude loss of about 0.16 (w h)^3 per period (the method's stability
function; tests/test_solvers.py), and components with w h >> 1 are damped to ~0 within a few
steps.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sps
from scipy.sparse.linalg import splu

from model import compiled as kernels
from model.errors import SceneError, StepFailure
from model.jacobian_chain import NativeJacobian
from model.solvers.base import EPS, Solver, as_csr, first_nonfinite, rms_norm
from model.solvers.blocktree import BlockTreeLU, NotStructured
from model.solvers.jacobian import ColoredJacobian
from model.solvers.rk45 import ButcherTableau
from model.solvers.second_order import SecondOrderLU
from model.solvers.velocity_tree import VelocityTreeLU

_G = "1767732205903/4055673282236"
ESDIRK32 = ButcherTableau.from_fractions(
    c=["0", "1767732205903/2027836641118", "3/5", "1"],
    A=[[],
       [_G, _G],
       ["2746238789719/10658868560708", "-640167445237/6845629431997", _G],
       ["1471266399579/7840856788654", "-4482444167858/7529755066697",
        "11266239266428/11593286722821", _G]],
    b=["1471266399579/7840856788654", "-4482444167858/7529755066697",
       "11266239266428/11593286722821", _G],
    b_hat=["2756255671327/12835298489170", "-10771552573575/22201958757719",
           "9247589265047/10645013368117", "2193209047091/5459859503100"],
    order=3, embedded_order=2)


class SDIRK(Solver):
    """ESDIRK3(2)4L[2]SA with sparse simplified Newton (see the module docstring).

    Options: ``fixed_step`` [s] or None (adaptive), ``newton_tol`` [-] (on the scaled Newton
    increment, a fraction of the local error tolerance; default max(10 eps/rtol, min(0.1,
    sqrt(rtol))): Hairer's RADAU5 rule with CVODE's coefficient 0.1 as the cap instead of 0.03,
    measured in benchmarks/README.md "Newton tolerance and refreshes"),
    ``max_newton`` (iterations per stage, default 7), ``jac_rate`` (default 0.5),
    ``jac_h_ratio`` (default 10), ``linear_solver`` ("auto": :class:`VelocityTreeLU` when the
    problem has a ``linear_layout`` with its kinematic states and its Jacobian fits it, else
    :class:`BlockTreeLU` on the whole state, else :class:`SecondOrderLU` when it has a
    ``second_order_layout``, else SuperLU; "block-tree": the same without the velocity tree;
    "superlu"),
    ``newton_refresh`` (Jacobians re-evaluated inside Newton per step attempt before a rejection,
    default 6; 0 = plain simplified Newton), ``newton_growth`` (factor >= 1 by which the step
    bound after a Newton failure grows per easy step, default 1.1; inf = no bound),
    ``predictor`` (Newton's start for each stage: "stage" the last stage value, x for the first,
    then at least two iterations per stage;
    "slope" the extrapolation base + h gamma K[i-1]; "auto", the default: "stage" when the
    problem has a ``linear_layout``, else "slope"), ``stage_loop`` (the Newton stage loop:
    "python" the reference :meth:`python_stages`, "compiled" ``model.compiled.esdirk`` (same
    decisions and iterates), "auto", the default: "compiled" when the problem's backend is
    compiled), ``step_loop`` (who takes the steps of an ``advance``: "python" ``Solver.advance``
    with :meth:`_step_impl`, the reference; "compiled" ``StageLoop.advance`` of
    ``model.compiled.esdirk``, every step of the ``advance`` in one call with the problem's
    compiled f and the block tree's solve called at C level, Python only for the Jacobian, its
    factorization and the problem's ``after_step`` (the same steps, bit for bit); it needs the
    compiled stage loop, and an ``advance`` at which the problem has no compiled f
    (``compiled_rhs``) or no ``quaternion_rows`` runs the Python steps; "auto", the default:
    "compiled" with the compiled stage loop).
    """

    name = "sdirk"
    tableau = ESDIRK32
    error_order = 2
    options = ("fixed_step", "newton_tol", "max_newton", "jac_rate", "jac_h_ratio", "linear_solver",
               "newton_refresh", "newton_growth", "predictor", "stage_loop", "step_loop")
    SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 5.0
    KEEP_H = (1.0, 1.2)     # growth inside this band is skipped: the LU stays valid
    NONFINITE_FACTOR = 0.25

    def __init__(self, problem, t0: float, x0: np.ndarray, *, fixed_step: float | None = None,
                 newton_tol: float | None = None, max_newton: int = 7, jac_rate: float = 0.5,
                 jac_h_ratio: float = 10.0, linear_solver: str = "auto", newton_refresh: int = 6,
                 newton_growth: float = 1.1, predictor: str = "auto", stage_loop: str = "auto",
                 step_loop: str = "auto", **kw: Any) -> None:
        if fixed_step is not None and not (np.isfinite(fixed_step) and fixed_step > 0):
            raise SceneError("solver.fixed_step", fixed_step, "None or a finite float > 0 [s]")
        if fixed_step is not None:
            kw.setdefault("first_step", fixed_step)
        if linear_solver not in ("auto", "block-tree", "superlu"):
            raise SceneError("solver.linear_solver", linear_solver, "one of 'auto', 'block-tree', 'superlu'")
        super().__init__(problem, t0, x0, **kw)
        self.fixed_step = None if fixed_step is None else float(fixed_step)
        self.newton_tol = float(newton_tol) if newton_tol is not None else \
            max(10 * EPS / self.rtol, min(0.1, self.rtol ** 0.5))
        if not self.newton_tol > 0:
            raise SceneError("solver.newton_tol", newton_tol, "a float > 0")
        if int(max_newton) < 1:
            raise SceneError("solver.max_newton", max_newton, "an integer >= 1")
        self.max_newton, self.jac_rate, self.jac_h_ratio = int(max_newton), jac_rate, jac_h_ratio
        if not (isinstance(newton_refresh, (int, np.integer)) and newton_refresh >= 0):
            raise SceneError("solver.newton_refresh", newton_refresh, "an integer >= 0")
        self.newton_refresh = int(newton_refresh)
        if not (isinstance(newton_growth, (int, float, np.integer, np.floating))
                and newton_growth >= 1):
            raise SceneError("solver.newton_growth", newton_growth, "a float >= 1 (inf: no bound)")
        self.newton_growth = float(newton_growth)
        self._h_newton = np.inf     # bound [s] on h after a Newton failure (inf: none)
        if predictor not in ("auto", "stage", "slope"):
            raise SceneError("solver.predictor", predictor, "one of 'auto', 'stage', 'slope'")
        if predictor == "auto":     # a chain with leaves: a longline, whose short lines snatch
            predictor = "stage" if problem.linear_layout() is not None else "slope"
        self.predictor = predictor
        if stage_loop not in ("auto", "compiled", "python"):
            raise SceneError("solver.stage_loop", stage_loop, "one of 'auto', 'compiled', 'python'")
        if stage_loop == "auto":
            stage_loop = "compiled" if problem.backend == "compiled" and kernels.esdirk else "python"
        if stage_loop == "compiled" and kernels.esdirk is None:
            kernels.require()
        self.stage_loop = stage_loop
        if step_loop not in ("auto", "compiled", "python"):
            raise SceneError("solver.step_loop", step_loop, "one of 'auto', 'compiled', 'python'")
        if step_loop == "compiled" and stage_loop != "compiled":
            raise SceneError("solver.step_loop", step_loop,
                             "'auto' or 'python' with stage_loop 'python' (the compiled steps "
                             "run the compiled stage loop)")
        self.step_loop = "compiled" if stage_loop == "compiled" and step_loop != "python" else "python"
        self.nrefresh = 0           # Jacobians re-evaluated inside Newton (diagnostic)
        self.gamma = float(self.tableau.A[-1, -1])
        self.err_norm = 0.0         # last filtered error norm (diagnostic in fixed-step mode)
        self.nnewton_fail = 0
        self._eta = 1.0             # Newton contraction memory theta/(1-theta), Hairer's faccon
        self.lu: Any = None
        self._h_lu = np.nan         # h [s] the LU was factored for (nan: none)
        self._J: sps.csr_matrix | None = None
        self._jac_current = False   # J was evaluated at the current (t, x)
        self._need_jac = True
        self._h_jac = np.nan
        self._worst, self._why = 0, "no step taken"
        # linear solver: the first layout the problem describes and its Jacobian fits, else SuperLU
        self._candidates: list = []
        if linear_solver != "superlu":
            tree = problem.linear_layout()
            if linear_solver == "auto":
                self._candidates.append((tree, VelocityTreeLU, "velocity-tree"))
            self._candidates += [(tree, BlockTreeLU, "block-tree"),
                                 (problem.second_order_layout(), SecondOrderLU, "second-order")]
        self._next_linear_solver()
        self._setup_jacobian(problem)
        if not self._need_jac:
            self._h_jac = self.h_abs
        self._native: NativeJacobian | None = None     # the compiled steps' Jacobian buffers
        self._native_runs = 0
        self._loop = None if stage_loop == "python" else kernels.esdirk.StageLoop(
            self.n, self.tableau.A, self.tableau.c, self.atol, self.rtol, self.newton_tol,
            self.max_newton, self.predictor == "slope")

    # ---- Jacobian and LU ------------------------------------------------------------------
    def _next_linear_solver(self) -> None:
        """The first remaining candidate whose layout the problem describes (SuperLU when
        none is left)."""
        self._tree, self._tree_J, self.linear_solver = None, None, "superlu"
        while self._candidates:
            lay, cls, label = self._candidates.pop(0)
            if lay is None:
                continue
            try:
                self._tree = cls(lay, self.n, compiled=(self.problem.backend == "compiled"))
            except NotStructured:
                continue
            self.linear_solver = label
            return

    def _setup_jacobian(self, problem) -> None:
        jac = problem.jac
        J0 = jac(self.t, self.x)
        if J0 is not None:
            self._jac_source, self.jac_kind = (lambda t, x, f: as_csr(jac(t, x), self.n)), \
                "analytic"
            self.njev += 1
            self._J, self._jac_current, self._need_jac = as_csr(J0, self.n), True, False
            return
        pattern = problem.jac_sparsity
        self.jac_kind = "colored" if pattern is not None else "dense"
        if pattern is None:     # dense FD = colouring of a full pattern (n colours)
            pattern = np.ones((self.n, self.n), dtype=bool)
        self.colored = ColoredJacobian(self.fun, pattern)
        self._jac_source = self.colored

    def _update_jacobian(self) -> None:
        # f0 = None: self.f is the z-form stage slope, exact only to the Newton tolerance,
        # which finite differences would divide by a ~1e-8 perturbation
        self._J = self._jac_source(self.t, self.x, None)
        self.njev += 1
        self._jac_current, self._need_jac = True, False
        self.lu, self._h_lu = None, np.nan

    def refresh_jacobian(self, t: float, Y: np.ndarray, h: float) -> bool:
        """J at an inner iterate (t [s], Y) and M factored again for the same h [s]; False if
        J is not finite there or M is singular (the caller then rejects the attempt)."""
        J = self._jac_source(t, Y, None)
        self.njev += 1
        self.nrefresh += 1
        self._jac_current = False       # J no longer belongs to the step start
        self._h_jac = h
        if not np.all(np.isfinite(J.data)):
            return False
        self._J = J
        try:
            self._factor(h)
        except (RuntimeError, np.linalg.LinAlgError):
            self.lu, self._h_lu = None, np.nan
            return False
        return True

    def _factor(self, h: float) -> None:
        self.nlu += 1
        self._h_lu = h
        while self._tree is not None:
            try:
                if self._tree_J is not self._J:
                    self._tree.set_jacobian(self._J)
                    self._tree_J = self._J
                self.lu = self._tree.factor(h * self.gamma)
                return
            except NotStructured:       # the structure does not fit: the next candidate from now on
                self._next_linear_solver()
            except (np.linalg.LinAlgError, RuntimeError):
                break                   # singular block or band at this matrix: SuperLU this once
        M = sps.identity(self.n, format="csc") - (h * self.gamma) * self._J.tocsc()
        self.lu = splu(sps.csc_matrix(M))

    # ---- the compiled steps -----------------------------------------------------------------
    def native_f(self) -> tuple | None:
        """The problem's compiled f at C level (``model/compiled/native.pxi``), or None."""
        rhs = self.problem.compiled_rhs()
        return None if rhs is None else rhs.native()

    def native_solve(self) -> tuple | None:
        """The solve of the last factorization at C level, or None (SuperLU, numpy path)."""
        lu = self.lu
        return lu.native_solve() if lu is not None and lu is self._tree else None

    def native_jacobian(self) -> tuple | None:
        """The Jacobian with its factorization and solve at C level, for the compiled step loop
        (``StageLoop.want_jacobian``): the problem's ``compiled_jacobian`` and the block tree's
        ``native_factor``; None where either has none now (the loop then calls
        ``_update_jacobian``, ``refresh_jacobian`` and ``_factor``, and asks again after)."""
        if self.jac_kind != "analytic" or self._tree is None:
            return None
        plan = self.problem.compiled_jacobian()
        if plan is None:
            return None
        nat = self._native
        if nat is None or nat.plan is not plan:     # this solver's buffers for the new chain
            if nat is not None:
                self._native_runs += nat.runs
            nat = self._native = NativeJacobian(plan)
        tree = self._tree.native_factor(nat.matrices[0], nat.data)
        if tree is None:
            return None
        scatters, factor, solve = tree
        return (nat.rhs, nat.holds, tuple(a.native() for a in nat.assemble),
                tuple(sc.native() for sc in scatters), factor, solve, nat.data, nat.matrices,
                self._tree, float(self.gamma))

    @property
    def nnative(self) -> int:
        """Jacobians the compiled steps made at C level (``native_jacobian``; diagnostic)."""
        return self._native_runs + (self._native.runs if self._native is not None else 0)

    def advance(self, t_end: float) -> None:
        """As ``Solver.advance``; with ``step_loop`` "compiled", every step in one call."""
        f = self.native_f() if self.step_loop == "compiled" else None
        rows = self.problem.quaternion_rows() if f is not None else None
        if rows is None:
            super().advance(t_end)
            return
        t_end = self.target(t_end)
        loop = self._loop
        start, stop = rows.indices(self.n)[:2]
        loop.set_native(f, self.native_solve())
        loop.want_jacobian(True)
        self._t_limit = t_end
        try:
            code, h = loop.advance(self, self.problem, t_end, self.tableau.e, start, (stop - start) // 4)
        finally:
            self._t_limit = np.inf
            self.nfev += loop.nfev
            loop.nfev = 0
            loop.set_native(None, None)
            loop.want_jacobian(False)
        if code == 1:
            raise self.fail(h, self._worst, self._why)
        if code == 2:
            raise StepFailure(self.t, self.component(self._worst), "time derivative is not finite")

    # ---- one step -------------------------------------------------------------------------
    def _equal_h(self, h: float, t_limit: float) -> float:
        """The largest step <= h [s] that splits the way to t_limit into equal steps."""
        if t_limit == np.inf:
            return h
        remaining = t_limit - self.t
        # the 1e-9 keeps round-off from adding a step
        return remaining / max(1.0, np.ceil(remaining / h * (1 - 1e-9)))

    def _step_impl(self, t_limit: float) -> None:
        fixed = self.fixed_step is not None
        t, x = self.t, self.x
        h_proposed, rejected = self.fixed_step if fixed else min(self.h_abs, self.max_step), False
        # equal steps to the advance() target: one factorization serves them all, where
        # clipping the last one would refactor twice per target
        h_abs = self._equal_h(h_proposed, t_limit)
        while True:
            h, t_new, clipped = self.clip(h_abs, t_limit)
            if h < self.h_min(t):
                raise self.fail(h, self._worst, self._why)
            if self._need_jac:
                self._update_jacobian()
                self._h_jac = h
            # (relative test: equal fixed steps from remaining / n differ in the last bits)
            if self.lu is None or not abs(self._h_lu - h) <= 1e-12 * h:
                try:
                    self._factor(h)
                except (RuntimeError, np.linalg.LinAlgError):      # I - h gamma J singular
                    self.lu, self._h_lu = None, np.nan
                    self.nrejected += 1
                    self._worst, self._why = 0, "singular iteration matrix"
                    h_abs, rejected = 0.5 * h, True
                    continue
            fresh = self._jac_current          # J belongs to this step's start
            refreshed = self.nrefresh
            ok, K, rate = self._stages(t, x, h)
            if not ok:
                self.nrejected += 1
                self.nnewton_fail += 1
                if self.nrefresh > refreshed:
                    # J was taken at an iterate of the failed attempt: the retry starts fresh
                    self._need_jac = True
                if not fresh and self.nrefresh == refreshed:
                    self._need_jac = True   # retry the same h with a fresh Jacobian
                else:
                    # fresh Jacobians (at the start or at iterates) did not converge: smaller h,
                    # and a bound that keeps the next steps from walking back into the failure
                    h_abs, rejected = 0.5 * h, True
                    if np.isfinite(self.newton_growth) and not fixed:
                        self._h_newton = h_abs
                continue
            x_new = self._x_stage
            err = self.lu.solve(h * (self.tableau.e @ K))    # stiff-aware filter M^{-1}
            ratio = err / self.scale(x, x_new)
            err_norm = rms_norm(ratio)
            if not np.isfinite(err_norm):
                self._worst, self._why = max(first_nonfinite(ratio), 0), "non-finite error"
                h_abs, rejected = h * self.NONFINITE_FACTOR, True
                self.nrejected += 1
                continue
            self.err_norm = err_norm
            if fixed or err_norm < 1.0:
                break
            self.nrejected += 1
            self._worst = int(np.argmax(np.abs(ratio)))
            self._why = f"error estimate {err_norm:.3g} x tolerance"
            h_abs = h * max(self.MIN_FACTOR, self.SAFETY * err_norm ** (-1.0 / 3.0))
            rejected = True
        h_next = self._next_h(h, err_norm, rejected, clipped, h_proposed)
        if np.isfinite(self._h_newton):
            # the bound grows only after a step Newton took easily (no refresh, fast rate)
            easy = self.nrefresh == refreshed and rate <= self.jac_rate
            self._h_newton = max(self._h_newton, h) * (self.newton_growth if easy else 1.0)
            if h_next > self._h_newton:
                # growth inside the KEEP_H band waits for the next one: the LU stays valid
                h_next = h if h < self._h_newton <= self.KEEP_H[1] * h else self._h_newton
        if rate > self.jac_rate or not (1 / self.jac_h_ratio <= h_next / self._h_jac
                                        <= self.jac_h_ratio):
            self._need_jac = True
        self.t, self.x, self.f, self.h_abs = t_new, x_new, K[-1].copy(), float(h_next)
        self._jac_current = False

    def _next_h(self, h: float, err_norm: float, rejected: bool, clipped: bool,
                h_proposed: float) -> float:
        if self.fixed_step is not None:
            return self.fixed_step
        factor = self.MAX_FACTOR if err_norm == 0 else \
            min(self.MAX_FACTOR, self.SAFETY * err_norm ** (-1.0 / 3.0))
        if rejected:
            factor = min(1.0, factor)
        if self.KEEP_H[0] <= factor <= self.KEEP_H[1]:
            factor = 1.0
        h_next = h * factor
        if clipped:     # a step cut by advance() says nothing against the earlier proposal
            h_next = max(h_next, h_proposed)
        return h_next

    def _stages(self, t: float, x: np.ndarray, h: float) -> tuple[bool, np.ndarray, float]:
        """Solve the implicit stages; (converged, stage derivatives K, max Newton rate)."""
        loop = self._loop
        if loop is None:
            return self.python_stages(t, x, h)
        ok, rate_max = loop.run(self, t, x, h, self.f, self._eta, self.newton_refresh)
        if ok:
            self._eta, self._x_stage = loop.eta, loop.x_stage
        else:
            self._worst, self._why = loop.worst, loop.why
        return ok, loop.K, rate_max

    def python_stages(self, t: float, x: np.ndarray, h: float) -> tuple[bool, np.ndarray, float]:
        """The reference stage loop (``stage_loop`` "python"; ``model.compiled.esdirk`` does
        the same in C)."""
        tab, hg, tol = self.tableau, h * self.gamma, self.newton_tol
        scale = self.atol + self.rtol * np.abs(x)
        K = np.empty((tab.stages, self.n))
        K[0] = self.f
        eta = max(self._eta, EPS) ** 0.8
        rate_max = 0.0
        refreshes = self.newton_refresh
        Y = x
        for i in range(1, tab.stages):
            base = x + h * (tab.A[i, :i] @ K[:i])
            if self.predictor == "slope":
                Y = base + hg * K[i - 1]    # extrapolation with the previous stage slope
            # else "stage": the last stage value (x for the first stage)
            dn_old, converged, k = np.inf, False, 0
            while k < self.max_newton:
                F = self.fun(t + tab.c[i] * h, Y)
                dY = self.lu.solve(base + hg * F - Y)
                bad = first_nonfinite(dY)
                if bad >= 0:
                    self._worst, self._why = bad, "non-finite Newton iterate"
                    return False, K, rate_max
                dn = rms_norm(dY / scale)
                failing = False
                if k > 0:
                    rate = dn / dn_old
                    if rate >= 1 and dn < tol:     # round-off floor, not divergence
                        Y = Y + dY
                        converged = True
                        break
                    rate_max = max(rate_max, rate)
                    # diverging, or too slow to reach tol within max_newton iterations
                    failing = rate >= 1 or rate ** (self.max_newton - k) / (1 - rate) * dn > tol
                    if not failing:
                        eta = rate / (1 - rate)
                if failing or (k == self.max_newton - 1 and not eta * dn < tol):
                    if refreshes > 0 and first_nonfinite(Y) < 0:
                        # the Jacobian went stale inside the step (stiff segments rotate):
                        # take it at the last iterate and restart this stage's Newton there
                        refreshes -= 1
                        if not self.refresh_jacobian(t + tab.c[i] * h, Y, h):
                            self._worst, self._why = 0, "Jacobian singular or not finite at an iterate"
                            return False, K, rate_max
                        # the rate that decides J's reuse is the new J's
                        dn_old, k, eta, rate_max = np.inf, 0, 1.0, 0.0
                        continue
                    self._worst = int(np.argmax(np.abs(dY) / scale))
                    self._why = (f"Newton not converging (rate {rate:.2f})" if failing
                                 else "Newton max iter")
                    return False, K, rate_max
                Y = Y + dY
                # from the last stage value the first correction is large: the contraction of
                # an earlier stage does not bound what remains of it, this stage's must
                if dn == 0 or (eta * dn < tol and (k > 0 or self.predictor == "slope")):
                    converged = True
                    break
                dn_old = dn
                k += 1
            if not converged:
                self._worst, self._why = int(np.argmax(np.abs(dY) / scale)), "Newton max iter"
                return False, K, rate_max
            # z-form: K from the stage equation, not f(Y), so Newton residuals are not
            # amplified by the stiff part of J
            K[i] = (Y - base) / hg
        self._eta, self._x_stage = eta, Y     # stiffly accurate: x_new is the last stage
        return True, K, rate_max

    # ---- discrete events and state --------------------------------------------------------
    def _invalidate(self, discrete_changed: bool) -> None:
        if discrete_changed:
            self._need_jac, self._eta = True, 1.0

    def _get_extra(self) -> dict[str, Any]:
        J = self._J if self._J is not None else sps.csr_matrix((self.n, self.n))
        return {"eta": self._eta, "h_lu": self._h_lu if self.lu is not None else np.nan,
                "h_jac": self._h_jac, "jac_current": float(self._jac_current),
                "need_jac": float(self._need_jac), "has_jac": float(self._J is not None),
                "jac_data": J.data.copy(), "jac_indices": J.indices.copy(),
                "jac_indptr": J.indptr.copy(), "err_norm": self.err_norm,
                "nnewton_fail": float(self.nnewton_fail), "nrefresh": float(self.nrefresh),
                "h_newton": self._h_newton}

    def _set_extra(self, s: dict[str, Any]) -> None:
        self._eta, self._h_jac = float(s["eta"]), float(s["h_jac"])
        self._jac_current, self._need_jac = bool(s["jac_current"]), bool(s["need_jac"])
        self.err_norm, self.nnewton_fail = float(s["err_norm"]), int(s["nnewton_fail"])
        self.nrefresh = int(s.get("nrefresh", 0))      # (absent from older saved states)
        self._h_newton = float(s.get("h_newton", np.inf))
        self._J = sps.csr_matrix((np.array(s["jac_data"], dtype=float),
                                 np.array(s["jac_indices"]), np.array(s["jac_indptr"])),
                                shape=(self.n, self.n)) if s["has_jac"] else None
        self.lu, self._h_lu = None, np.nan
        self._tree_J = None         # the linear solver holds another J's values
        if np.isfinite(s["h_lu"]) and self._J is not None:
            # SuperLU is deterministic: refactoring the same matrix gives the same LU
            self._factor(float(s["h_lu"]))
            self.nlu -= 1

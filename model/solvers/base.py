"""Common interface of the time integrators, in the style of ``scipy.integrate._ivp``.

A :class:`Solver` advances one :class:`OdeProblem` ``dx/dt = f(t, x)``; times are in s, the state
carries whatever SI units the problem uses (m, m/s, unit quaternions, ...). ``step()`` wraps the
method-specific ``_step_impl()`` and does what every method shares: projection of the accepted
state, the problem's discrete-state update and the step counters.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Callable

import numpy as np
import scipy.sparse as sps

from model.errors import SceneError, StepFailure

EPS = float(np.finfo(float).eps)


class OdeProblem:
    """What a solver needs from a model, declared explicitly (no feature is looked up by
    name): a problem subclasses this and overrides what it has.

    ``n`` and ``fun`` are mandatory. ``jac(t, x)``: analytic Jacobian (sparse or dense) or
    None, a new matrix at each call or one the problem does not change afterwards (the implicit
    solver keeps it across steps without a copy); ``jac_sparsity``: structural (n, n) pattern
    for a coloured finite-difference Jacobian, or None (dense differences); ``project(x)``:
    called on every accepted state (e.g. quaternion renormalisation); ``after_step(t, x) ->
    bool``: discrete-state update,
    True if it changed (the solver then drops FSAL values, Newton history and its Jacobian),
    ``after_step_needed()``: False while it can change nothing;
    ``component_name(i)``: names state index ``i`` in error messages; ``linear_layout()`` and
    ``second_order_layout()``: structures the implicit solver's linear algebra can use
    (``model.solvers.blocktree``, ``model.solvers.second_order``), or None;
    ``compiled_rhs()``: f as one compiled kernel (``model.compiled.explicit.LineRhs``), up to date
    with the problem's inputs at each call, or None; the explicit solver's compiled loop calls it
    without Python where it is ``node_only`` (then ``project`` and ``after_step`` do nothing);
    ``compiled_jacobian()``: ``jac`` as one compiled call on that kernel's buffers
    (``model.jacobian_chain.StepChainPlan``) for sdirk's compiled steps, or None (then ``jac``).
    """

    n: int = 0
    jac_sparsity: Any = None
    backend: str = "numpy"     # "compiled": the linear algebra by model.compiled (as the System's)

    def fun(self, t: float, x: np.ndarray) -> np.ndarray:
        """Time derivative dx/dt [state units / s], shape (n,)."""
        raise NotImplementedError

    def jac(self, t: float, x: np.ndarray) -> Any:
        return None

    def project(self, x: np.ndarray) -> np.ndarray:
        return x

    def after_step(self, t: float, x: np.ndarray) -> bool:
        return False

    def after_step_needed(self) -> bool:
        """False while ``after_step`` cannot change anything until the state is set again
        (every block of a longline slipped, say): sdirk's compiled steps then do not call it.
        Asked at each ``advance`` and after each change of the discrete state."""
        return True

    def component_name(self, i: int) -> str:
        return f"x[{int(i)}]"

    def linear_layout(self) -> dict | None:
        return None

    def second_order_layout(self) -> dict | None:
        return None

    def compiled_rhs(self) -> Any:
        return None

    def compiled_jacobian(self) -> Any:
        return None

    def quaternion_rows(self) -> slice | None:
        """The rows of the unit quaternions (4 per body) when renormalising them is all
        ``project`` does, so that a compiled step loop can do it (sdirk's ``step_loop``); None
        (the default) when ``project`` may do anything else."""
        return None


class SparsityMemo:
    """The sparsity pattern of the matrix last ``remember``-ed: ``same(J)`` is True when J's
    (format, indptr, indices) are that pattern. A copy is compared, and the arrays themselves
    are remembered too: a J that shares them (the System's Jacobians share their pattern's
    arrays) has the same pattern without a compare (``OdeProblem.jac``: a problem does not
    change a matrix it has handed over). Remember a pattern only once the maps built for it
    exist (a build that raises leaves the memo as it was)."""

    def __init__(self) -> None:
        self._copy: tuple | None = None
        self._seen: tuple | None = None

    def same(self, J: Any) -> bool:
        seen = self._seen
        if seen is not None and J.indptr is seen[1] and J.indices is seen[2] and J.format == seen[0]:
            return True
        c = self._copy
        if c is None or c[0] != J.format or not (np.array_equal(c[1], J.indptr)
                                                and np.array_equal(c[2], J.indices)):
            return False
        self._seen = (J.format, J.indptr, J.indices)
        return True

    def remember(self, J: Any) -> None:
        self._copy = (J.format, J.indptr.copy(), J.indices.copy())
        self._seen = (J.format, J.indptr, J.indices)


def rms_norm(x: np.ndarray) -> float:
    """Root-mean-square norm (the ``norm`` of scipy's solvers)."""
    return float(np.linalg.norm(x) / np.sqrt(x.size)) if x.size else 0.0


def select_initial_step(fun: Callable[[float, np.ndarray], np.ndarray], t0: float,
                        x0: np.ndarray, f0: np.ndarray, order: int, rtol: float,
                        atol: np.ndarray | float, max_step: float) -> float:
    """First step [s] after Hairer, Norsett & Wanner, Solving ODEs I, sec. II.4 (as scipy).

    ``order`` is the order of the error estimator: the error scales as ``h**(order + 1)``.
    """
    scale = atol + np.abs(x0) * rtol
    d0, d1 = rms_norm(x0 / scale), rms_norm(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, max_step)
    f1 = fun(t0 + h0, x0 + h0 * f0)
    d2 = rms_norm((f1 - f0) / scale) / h0
    if not np.isfinite(d2):     # the trial point is outside the model's domain: stay cautious
        return h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100 * h0, h1, max_step)


def first_nonfinite(x: np.ndarray) -> int:
    """Index of the first NaN/inf entry, -1 if all are finite."""
    bad = np.flatnonzero(~np.isfinite(x))
    return int(bad[0]) if bad.size else -1


class Solver(ABC):
    """Base class of all integrators.

    Parameters: ``rtol`` [-] and ``atol`` [state units, scalar or shape (n,)] define the error
    scale ``atol + rtol*|x|``; ``max_step`` [s] bounds the step; ``first_step`` [s] overrides the
    automatic first step. Method options come as keywords; unknown ones raise SceneError.

    Attributes: ``t`` [s], ``x``, ``h_abs`` (next step size [s]) and the counters ``nfev``,
    ``njev``, ``nlu``, ``naccepted``, ``nrejected``.
    """

    name = "base"
    options: tuple[str, ...] = ()        # method options accepted as keywords
    error_order = 1                      # order of the error estimator (for the first step)
    # Minimum step [s] is H_MIN_REL * max(1, |t|): below it the step is declared failed.
    H_MIN_REL = 1e-10
    COUNTERS = ("nfev", "njev", "nlu", "naccepted", "nrejected")

    def __init__(self, problem: OdeProblem, t0: float, x0: np.ndarray, *, rtol: float = 1e-4,
                 atol: float | np.ndarray = 1e-6, max_step: float = np.inf,
                 first_step: float | None = None, **options: Any) -> None:
        for key in options:
            if key not in self.options:
                raise SceneError(f"solver.{key}", options[key],
                                 f"one of {', '.join(repr(o) for o in self.options) or 'none'}")
        self.problem = problem
        self.n = int(problem.n)
        x = np.array(x0, dtype=float).reshape(-1)
        if x.shape != (self.n,):
            raise SceneError("solver.x0", x.shape, f"a state vector of shape ({self.n},)")
        if not (np.isfinite(rtol) and rtol > 0):
            raise SceneError("solver.rtol", rtol, "a finite float > 0")
        # scipy's floor: tighter than ~100 eps cannot be met in double precision
        self.rtol = max(float(rtol), 100 * EPS)
        atol_arr = np.asarray(atol, dtype=float)
        if atol_arr.shape not in ((), (self.n,)) or np.any(atol_arr < 0) \
                or not np.all(np.isfinite(atol_arr)):
            raise SceneError("solver.atol", atol, f"a float >= 0 or an array of shape ({self.n},)")
        self.atol = float(atol_arr) if atol_arr.shape == () else atol_arr.copy()
        if not max_step > 0:
            raise SceneError("solver.max_step", max_step, "a float > 0 [s]")
        self.max_step = float(max_step)
        if first_step is not None and not (np.isfinite(first_step) and first_step > 0):
            raise SceneError("solver.first_step", first_step, "None or a finite float > 0 [s]")
        self.t, self.x = float(t0), x
        for c in self.COUNTERS:
            setattr(self, c, 0)
        self._fun_raw = problem.fun
        self._t_limit = np.inf
        i = first_nonfinite(x)
        if i >= 0:
            raise StepFailure(self.t, self.component(i), "initial state is not finite")
        self.f = self._checked_fun(self.t, x)       # FSAL value dx/dt at (t, x)
        if first_step is None:
            h = select_initial_step(self.fun, self.t, x, self.f, self.error_order, self.rtol,
                                    self.atol, self.max_step)
        else:
            h = min(float(first_step), self.max_step)
        self.h_abs = float(h)

    # ---- helpers for subclasses -----------------------------------------------------------
    def fun(self, t: float, x: np.ndarray) -> np.ndarray:
        """The problem's RHS, counted in ``nfev``."""
        self.nfev += 1
        return np.asarray(self._fun_raw(t, x), dtype=float)

    def _checked_fun(self, t: float, x: np.ndarray) -> np.ndarray:
        # A non-finite derivative at an accepted state cannot be cured by a smaller step.
        f = self.fun(t, x)
        i = first_nonfinite(f)
        if i >= 0:
            raise StepFailure(t, self.component(i), "time derivative is not finite")
        return f

    def component(self, i: int) -> str:
        """Name of state index ``i`` (the problem's ``component_name``)."""
        return str(self.problem.component_name(int(i)))

    def h_min(self, t: float) -> float:
        """Smallest admissible step [s] at time t."""
        return self.H_MIN_REL * max(1.0, abs(t))

    def scale(self, x: np.ndarray, x_new: np.ndarray) -> np.ndarray:
        """Error scale atol + rtol*max(|x|, |x_new|) [state units]."""
        return self.atol + self.rtol * np.maximum(np.abs(x), np.abs(x_new))

    def clip(self, h: float, t_limit: float) -> tuple[float, float, bool]:
        """(h, t_new, clipped): the step is cut to land exactly on t_limit.

        A remainder below the minimum step is absorbed so that no sliver step follows.
        """
        if t_limit == np.inf:
            return h, self.t + h, False
        remaining = t_limit - self.t
        if h >= remaining or remaining - h < self.h_min(t_limit):
            return remaining, t_limit, True
        return h, self.t + h, False

    def fail(self, h: float, i: int, reason: str) -> StepFailure:
        """The StepFailure raised when h [s] fell below h_min; i = worst component."""
        return StepFailure(self.t, self.component(i),
                           f"step size {h:.3g} s below the minimum {self.h_min(self.t):.3g} s "
                           f"({reason})")

    # ---- public interface -----------------------------------------------------------------
    def step(self) -> None:
        """Take one accepted internal step (never beyond an ``advance`` target)."""
        self._step_impl(self._t_limit)
        self.naccepted += 1
        xp = self.problem.project(self.x)
        changed_x = xp is not self.x and not np.array_equal(xp, self.x)
        if changed_x:
            # the FSAL derivative belongs to the unprojected state: f at the projected one,
            # made before the discrete update, which then reads that evaluation (no second f)
            self.x = np.asarray(xp, dtype=float)
            self.f = self._checked_fun(self.t, self.x)
        changed_d = bool(self.problem.after_step(self.t, self.x))
        if changed_d:           # and to the old discrete state
            self.f = self._checked_fun(self.t, self.x)
        if changed_x or changed_d:
            self._invalidate(changed_d)

    def target(self, t_end: float) -> float:
        """``t_end`` [s] as a float, checked: an ``advance`` goes forward (or stays)."""
        t_end = float(t_end)
        if not t_end >= self.t:
            raise SceneError("solver.t_end", t_end, f"a time >= the current time {self.t!r} s")
        return t_end

    def advance(self, t_end: float) -> None:
        """Integrate to exactly ``t_end`` [s] (the last step is clipped, no overshoot)."""
        t_end = self.target(t_end)
        try:
            self._t_limit = t_end
            while self.t < t_end:
                self.step()
        finally:
            self._t_limit = np.inf

    def get_state(self) -> dict[str, Any]:
        """Everything needed to resume bitwise identically: floats and numpy arrays only."""
        state: dict[str, Any] = {"t": self.t, "x": self.x.copy(), "f": self.f.copy(),
                                 "h_abs": self.h_abs}
        for c in self.COUNTERS:
            state[c] = float(getattr(self, c))
        state.update(self._get_extra())
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a ``get_state`` result (bitwise)."""
        x = np.array(state["x"], dtype=float)
        if x.shape != (self.n,):
            raise SceneError("solver.state.x", x.shape, f"a state vector of shape ({self.n},)")
        self.t, self.x, self.f = float(state["t"]), x, np.array(state["f"], dtype=float)
        self.h_abs = float(state["h_abs"])
        for c in self.COUNTERS:
            setattr(self, c, int(state[c]))
        self._set_extra(state)

    # ---- method-specific ------------------------------------------------------------------
    @abstractmethod
    def _step_impl(self, t_limit: float) -> None:
        """Take one accepted step ending at or before t_limit; update t, x, f and h_abs."""

    def _invalidate(self, discrete_changed: bool) -> None:
        """The state was projected or the discrete state changed: drop derived data."""

    def _get_extra(self) -> dict[str, Any]:
        return {}

    def _set_extra(self, state: dict[str, Any]) -> None:
        pass


def as_csr(J: Any, n: int) -> sps.csr_matrix:
    """A Jacobian (sparse or dense) as float CSR of shape (n, n); a float CSR matrix itself, not
    a copy (``OdeProblem.jac``'s contract: the solver may keep what jac returns)."""
    J = sps.csr_matrix(J, dtype=float) if not sps.issparse(J) else J.tocsr().astype(float, copy=False)
    if J.shape != (n, n):
        raise SceneError("problem.jac", J.shape, f"a matrix of shape ({n}, {n})")
    return J

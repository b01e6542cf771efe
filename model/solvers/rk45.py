"""Explicit Runge-Kutta 5(4) of Dormand & Prince, with the step control of scipy's ``RK45``.

Reference: J. R. Dormand, P. J. Prince, "A family of embedded Runge-Kutta formulae",
J. Comput. Appl. Math. 6 (1980) 19-26; controller as in Hairer, Norsett & Wanner, Solving ODEs I,
sec. II.4 and ``scipy.integrate.RK45`` (safety 0.9, factors in [0.2, 10], no growth right after a
rejection). Explicit: use it for non-stiff scenes; a taut line (omega ~ 1e3 rad/s) limits the
step to ~3.3/omega ~ 3 ms whatever the tolerance.

Option ``loop``: "python" (``_step_impl``, the reference), "compiled" (``model.compiled.explicit``:
the same steps in C with the problem's ``compiled_rhs``, one call per ``advance``) or "auto"
(compiled when the problem has a compiled f, else python). An ``advance`` for which the problem
has no compiled f at that moment runs the Python loop.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as Fr

import numpy as np

from model import compiled
from model.errors import SceneError
from model.solvers.base import OdeProblem, Solver, first_nonfinite, rms_norm


@dataclass(frozen=True)
class ButcherTableau:
    """Runge-Kutta coefficients: ``c`` (s,), ``A`` (s, s), weights ``b`` of the propagated
    solution (order ``order``) and ``b_hat`` of the embedded one (order ``embedded_order``)."""

    c: np.ndarray
    A: np.ndarray
    b: np.ndarray
    b_hat: np.ndarray
    order: int
    embedded_order: int = -1

    def __post_init__(self) -> None:
        if self.embedded_order < 0:
            object.__setattr__(self, "embedded_order", self.order - 1)

    @property
    def stages(self) -> int:
        return len(self.c)

    @property
    def e(self) -> np.ndarray:
        """Weights of the local error estimate b - b_hat."""
        return self.b - self.b_hat

    @staticmethod
    def from_fractions(c, A, b, b_hat, order: int, embedded_order: int = -1) -> "ButcherTableau":
        """Build from exact rationals (strings or Fractions), rounded once to float."""
        f = np.vectorize(lambda v: float(Fr(v)), otypes=[float])
        s = len(c)
        A_full = np.zeros((s, s))
        for i, row in enumerate(A):
            A_full[i, :len(row)] = f(np.array(row, dtype=object)) if len(row) else []
        return ButcherTableau(f(np.array(c, dtype=object)), A_full, f(np.array(b, dtype=object)),
                              f(np.array(b_hat, dtype=object)), order, embedded_order)


# Dormand-Prince 5(4), 7 stages, the 7th is the FSAL evaluation f(t + h, x_new).
DOPRI5 = ButcherTableau.from_fractions(
    c=["0", "1/5", "3/10", "4/5", "8/9", "1", "1"],
    A=[[],
       ["1/5"],
       ["3/40", "9/40"],
       ["44/45", "-56/15", "32/9"],
       ["19372/6561", "-25360/2187", "64448/6561", "-212/729"],
       ["9017/3168", "-355/33", "46732/5247", "49/176", "-5103/18656"],
       ["35/384", "0", "500/1113", "125/192", "-2187/6784", "11/84"]],
    b=["35/384", "0", "500/1113", "125/192", "-2187/6784", "11/84", "0"],
    b_hat=["5179/57600", "0", "7571/16695", "393/640", "-92097/339200", "187/2100", "1/40"],
    order=5, embedded_order=4)


class RK45(Solver):
    """Dormand-Prince 5(4) with FSAL; error norm RMS(err / (atol + rtol*max(|x|, |x_new|)))."""

    name = "rk45"
    tableau = DOPRI5
    error_order = 4
    SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0      # scipy's RK45 choices
    NONFINITE_FACTOR = 0.25     # NaN/inf in a trial state: shrink fast, the limit is h_min
    options = ("loop",)

    def __init__(self, problem: OdeProblem, t0: float, x0: np.ndarray, *, loop: str = "auto",
                 **kw) -> None:
        if loop not in ("auto", "compiled", "python"):
            raise SceneError("solver.loop", loop, "one of 'auto', 'compiled', 'python'")
        super().__init__(problem, t0, x0, **kw)
        rhs = None if compiled.explicit is None else problem.compiled_rhs()
        has_rhs = rhs is not None and rhs.node_only     # bodies: projection, discrete updates
        if loop == "compiled" and not has_rhs:
            raise SceneError("solver.loop", loop, "'auto' or 'python': this problem has no compiled f "
                             "(model.system.System.compiled_rhs says which scenes have one)")
        self.loop = "compiled" if loop == "compiled" or (loop == "auto" and has_rhs) else "python"
        tab = self.tableau
        self._loop = None if self.loop == "python" else compiled.explicit.ExplicitLoop(
            self.n, tab.A, tab.c, tab.e, self.atol, self.rtol, self.SAFETY, self.MIN_FACTOR,
            self.MAX_FACTOR, self.NONFINITE_FACTOR, -1.0 / (tab.embedded_order + 1), self.H_MIN_REL)

    def advance(self, t_end: float) -> None:
        """As ``Solver.advance``; with the compiled loop, every step in one call."""
        rhs = None if self._loop is None else self.problem.compiled_rhs()
        if rhs is None or not rhs.node_only:
            super().advance(t_end)
            return
        t_end = self.target(t_end)
        lp = self._loop
        before = lp.nfev, lp.naccepted, lp.nrejected
        failed, t, x, f, h_abs, h = lp.advance(rhs, self.t, self.x, self.f, self.h_abs, t_end,
                                               self.max_step)
        self.nfev += lp.nfev - before[0]
        self.naccepted += lp.naccepted - before[1]
        self.nrejected += lp.nrejected - before[2]
        if lp.naccepted > before[1]:
            self.t, self.x, self.f, self.h_abs = t, x, f, h_abs
        if failed:
            raise self.fail(h, lp.worst, lp.why)

    def _step_impl(self, t_limit: float) -> None:
        tab, t, x = self.tableau, self.t, self.x
        exponent = -1.0 / (tab.embedded_order + 1)
        h_abs = min(self.h_abs, self.max_step)
        h_proposed = h_abs
        rejected = False
        K = np.empty((tab.stages, self.n))
        while True:
            h, t_new, clipped = self.clip(h_abs, t_limit)
            if h < self.h_min(t):
                raise self.fail(h, self._worst, self._why)
            K[0] = self.f
            for s in range(1, tab.stages):
                # the last row of A equals b: stage 7 is evaluated at x_new (FSAL)
                xs = x + h * (tab.A[s, :s] @ K[:s])
                K[s] = self.fun(t + tab.c[s] * h, xs)
            x_new = xs
            err = h * (tab.e @ K)
            bad = first_nonfinite(K[-1])
            if bad < 0:
                bad = first_nonfinite(x_new)
            if bad >= 0:
                err_norm, self._worst, self._why = np.inf, bad, "non-finite state or derivative"
            else:
                ratio = err / self.scale(x, x_new)
                err_norm = rms_norm(ratio)
            if err_norm < 1.0:
                factor = self.MAX_FACTOR if err_norm == 0 else \
                    min(self.MAX_FACTOR, self.SAFETY * err_norm ** exponent)
                if rejected:
                    factor = min(1.0, factor)
                h_next = h * factor
                if clipped:     # a step cut by advance() says nothing against the proposal
                    h_next = max(h_next, h_proposed)
                break
            self.nrejected += 1
            rejected = True
            if np.isfinite(err_norm):
                self._worst = int(np.argmax(np.abs(ratio)))
                self._why = f"error estimate {err_norm:.3g} x tolerance"
                h_abs = h * max(self.MIN_FACTOR, self.SAFETY * err_norm ** exponent)
            else:
                h_abs = h * self.NONFINITE_FACTOR
        self.t, self.x, self.f, self.h_abs = t_new, x_new, K[-1].copy(), float(h_next)

    _worst, _why = 0, "no step taken"

"""Static equilibrium under gravity, buoyancy and steady current drag.

Unknowns are the positions only (node positions, body centres and body rotations); velocities
are zero, so structural damping vanishes and drag comes from the current alone. The residual is
the acceleration each degree of freedom would have, r(q) = M^-1 F(q, u = 0), and the update is
pseudo-transient continuation (Kelley & Keyes 1998): solve (mu I - J) dq = r with J = dr/dq and
mu = 1/h^2 shrinking as the residual falls (switched evolution relaxation). Large mu is a small,
heavily damped dynamic step, which is what lets slack lines and free-spinning bodies converge;
small mu is Newton's method, quadratic near the solution. A body's rotation is updated as
q <- q ⊗ exp(dtheta/2) with dtheta in the body frame, so no orientation is singular.

J is the System's analytic Jacobian in these reduced coordinates (``use_fd``: a finite-difference
one, coloured by the coupling graph of the structure: two blocks share a colour when no segment
joins them or a common neighbour, a few dozen residual evaluations whatever the size).

Convergence is max |r| < tol, or, once a step no longer halves the residual, every |r_i| below
the round-off floor of its DOF (``_roundoff_floor``): on a long line of short stiff segments the
floor exceeds any fixed tol (300 segments of the single-line scene: 2e-7 m/s^2), and iterating
further only stirs noise.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from model.solvers.blocktree import BlockTreeLU, NotStructured


_EPS = float(np.finfo(float).eps)
# the last equilibrium found for each system: a solve that starts there (Simulator.initialize
# re-solving after blocks slipped) is a warm start
_LAST: "weakref.WeakKeyDictionary[object, np.ndarray]" = weakref.WeakKeyDictionary()


@dataclass
class StaticResult:
    x: np.ndarray            # full state at equilibrium (velocities zero)
    residual: float          # max |acceleration| [m/s^2 or rad/s^2]
    iterations: int
    nfev: int
    converged: bool
    floor: float = 0.0       # largest round-off floor of the residual at x [m/s^2 or rad/s^2]


class StaticSolver:
    """Static equilibrium of a :class:`model.system.System`."""

    def __init__(self, system, tol: float = 1e-8, max_iter: int = 300, t: float = 0.0,
                 linear_solver: str = "auto") -> None:
        # t [s]: the time of the equilibrium (the supports' positions at t; the waves are off);
        # linear_solver: "auto" (the block tree where the structure has a chain) or "superlu"
        if linear_solver not in ("auto", "superlu"):
            raise ValueError(f"linear_solver = {linear_solver!r}: one of 'auto', 'superlu'")
        self.sys, self.tol, self.max_iter, self.t = system, tol, max_iter, float(t)
        # initial trust radius: a fraction of the shortest segment, so a slack line tightens
        # over a few steps instead of jumping past taut
        self.step_limit = 0.25 * float(np.min(system.structure.seg.L0))
        lay = self.layout = system.layout
        self.Nn, self.B = lay.n_nodes, lay.n_bodies
        self.nr = 3 * self.Nn + 6 * self.B          # reduced unknowns
        self._blocks = self._dof_blocks()
        self._colors = self._color_blocks()
        #: the block-tree solver of mu I - J (None: SuperLU)
        self.tree = self._block_tree() if linear_solver == "auto" else None
        self.nfev = 0
        self.use_fd = False          # True: coloured finite differences instead of analytic
        self.weighted = True         # merit weighted by sqrt(mass) (see _merit_weights)
        self.history: list[tuple[float, float, float]] = []   # (residual, mu, line-search step)

    # --------------------------------------------------------------- coordinates
    def _dof_blocks(self) -> list[np.ndarray]:
        """Reduced-DOF index blocks: one per node (3), per body (6: 3 position + 3 rotation)."""
        blocks = [np.arange(3 * i, 3 * i + 3) for i in range(self.Nn)]
        off = 3 * self.Nn
        blocks += [np.concatenate([off + np.arange(3 * j, 3 * j + 3),
                                   off + 3 * self.B + np.arange(3 * j, 3 * j + 3)]) for j in range(self.B)]
        return blocks

    def _block_tree(self) -> BlockTreeLU | None:
        """The block-tree solver (``model.solvers.blocktree``) on the reduced unknowns, from the
        System's chain-with-leaves layout of the state: main-line nodes form the chain (3 DOFs
        each), bodies and point masses are leaves; None for a scene without a chain (a net),
        where SuperLU factors mu I - J."""
        layout = self.sys.linear_layout()
        if layout is None:
            return None
        jac = self.sys.jacobian
        rows, _, _ = jac.state_maps()
        dof = jac.dof_table()
        red = -np.ones(self.sys.n, np.int64)        # reduced DOF of each velocity state
        ok = rows >= 0
        red[rows[ok]] = dof[ok]
        nm = self.sys.structure.chain
        leaves = []
        for idx, parent in layout["leaves"]:
            r = red[np.asarray(idx)]
            keep = np.all(r >= 0, axis=0)           # the velocity columns of the leaf's states
            if keep.any():                          # (a Coulomb slider has none: not unknown)
                leaves.append((r[:, keep], parent))
        try:
            return BlockTreeLU({"core": dof[:nm, :3], "core_bandwidth": 1, "leaves": leaves}, self.nr,
                               compiled=self.sys.backend == "compiled")
        except NotStructured:
            return None

    def _step(self, J: sps.spmatrix, mu: float, r: np.ndarray) -> np.ndarray:
        """dq solving (mu I - J) dq = r: the block tree as (I - J/mu) dq = r/mu where J fits it,
        else SuperLU; RuntimeError / LinAlgError if the matrix is singular."""
        if self.tree is not None:
            try:
                self.tree.set_jacobian(J)
                return self.tree.factor(1.0 / mu).solve(r / mu)
            except NotStructured:           # a coupling outside the layout: SuperLU from now on
                self.tree = None
        A = (sps.identity(self.nr, format="csc") * mu - J).tocsc()
        return spla.splu(A).solve(r)

    def _block_graph(self) -> list[set[int]]:
        """Nodes and bodies coupled by a segment or another element (sliders left out: their
        states are not unknowns here)."""
        nb = self.Nn + self.B
        adj: list[set[int]] = [set() for _ in range(nb)]
        for p, q in self.sys.component_pairs():
            for a, b in zip(np.asarray(p).tolist(), np.asarray(q).tolist()):
                if a < nb and b < nb and a != b:
                    adj[a].add(b); adj[b].add(a)
        return adj

    def _color_blocks(self) -> list[list[int]]:
        """Greedy distance-2 colouring of the block graph."""
        adj = self._block_graph()
        color = -np.ones(len(adj), int)
        for v in range(len(adj)):
            near = set(adj[v])
            for w in adj[v]:
                near |= adj[w]
            used = {color[w] for w in near if color[w] >= 0}
            c = 0
            while c in used:
                c += 1
            color[v] = c
        return [list(np.nonzero(color == c)[0]) for c in range(color.max() + 1)] if len(adj) else []

    def _apply(self, x: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """x with the reduced increment dq applied (positions added, rotations composed)."""
        lay = self.layout
        x = x.copy()
        n3, b3 = 3 * self.Nn, 3 * self.B
        x[lay.s_pos] += dq[:n3]
        x[lay.s_rb] += dq[n3:n3 + b3]
        if self.B:
            q = x[lay.s_quat].reshape(-1, 4)
            th = dq[n3 + b3:].reshape(-1, 3)
            ang = np.linalg.norm(th, axis=1)
            axis = th / np.maximum(ang, 1e-300)[:, None]
            dqt = np.concatenate([np.cos(ang / 2)[:, None], np.sin(ang / 2)[:, None] * axis], axis=1)
            x[lay.s_quat] = _qmul(q, dqt).ravel()
            x = self.sys.project(x)
        return x

    def residual(self, x: np.ndarray) -> np.ndarray:
        lay = self.layout
        self.nfev += 1
        # the one-kernel f where the scene has one (evaluate's values, bit for bit), whose
        # buffers the Jacobian at this iterate then reads without a new f
        dx = self.sys.fun(self.t, x)
        return np.concatenate([dx[lay.s_vel], dx[lay.s_vb], dx[lay.s_omega]])

    def jacobian(self, x: np.ndarray, r0: np.ndarray) -> sps.csc_matrix:
        rows, cols, vals = [], [], []
        adj = self._block_graph()
        for colour in self._colors:
            width = max(len(self._blocks[b]) for b in colour)
            for j in range(width):
                dq = np.zeros(self.nr)
                idx = [self._blocks[b][j] for b in colour if j < len(self._blocks[b])]
                h = np.full(len(idx), 1e-7)   # positions [m] and rotations [rad] alike
                dq[idx] = h
                dr = (self.residual(self._apply(x, dq)) - r0)
                for b, i_col, hh in zip([b for b in colour if j < len(self._blocks[b])], idx, h):
                    rr = np.concatenate([self._blocks[w] for w in ({b} | adj[b])])
                    rows.append(rr); cols.append(np.full(len(rr), i_col)); vals.append(dr[rr] / hh)
        J = sps.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.nr, self.nr))
        return J

    def _jac(self, x: np.ndarray, r: np.ndarray) -> sps.spmatrix:
        """Analytic reduced Jacobian, or the coloured FD one with ``use_fd``."""
        if not self.use_fd:
            return self.sys.jacobian.acceleration(self.t, x)[0]
        return self.jacobian(x, r)

    def _merit_weights(self) -> np.ndarray:
        """sqrt(mass) per reduced DOF: the merit |M^1/2 a| = |M^-1/2 F| weighs every DOF by its
        inertia, so light stiff line nodes do not drown the heavy bodies (and vice versa)."""
        if not self.weighted:
            return np.ones(self.nr)
        parts = [np.repeat(self.sys.node_mass_eff, 3)]
        if self.B:
            b = self.sys.rigid.data
            parts += [(b.mass[:, None] + b.added).ravel(), b.inertia.ravel()]
        return np.sqrt(np.concatenate(parts))

    def _roundoff_floor(self, J: sps.spmatrix, x: np.ndarray) -> np.ndarray:
        """Residual round-off alone produces, per reduced DOF [m/s^2 or rad/s^2].

        Positions are absolute coordinates known to eps |p| [m] (a segment's length, hence its
        tension, carries that error), rotations are known to eps [rad] (unit quaternions), so
        the accelerations are uncertain by eps sum_j |J_ij| |q_j|, row by row (sharing a
        node's largest row would lend the axial round-off of a taut line to its transverse
        rows and stop far from equilibrium at large coordinates: a 100 m line 1e6 m from the
        origin stopped with its sag 79 % off).
        """
        lay = self.layout
        parts = [np.abs(x[lay.s_pos]).reshape(-1, 3).max(axis=1)]
        if self.B:
            parts += [np.abs(x[lay.s_rb]).reshape(-1, 3).max(axis=1), np.ones(self.B)]
        q = np.repeat(np.concatenate(parts), 3)
        f = abs(J) @ q
        return _EPS * f

    def _converged(self, r: np.ndarray, floor: np.ndarray, stalled: bool) -> bool:
        """Below tol, or stalled (the last step did not halve the merit) at round-off."""
        a = np.abs(r)
        return bool(a.max(initial=0.0) < self.tol or (stalled and np.all(a <= floor)))

    # --------------------------------------------------------------- iteration
    def solve(self, x0: np.ndarray, stages: tuple[float, ...] = (1e-3, 1e-2, 1e-1, 1.0)) -> StaticResult:
        """Equilibrium from x0; first tried directly, then by continuation in line stiffness.

        Continuation solves with every segment's EA scaled by each factor of ``stages`` in turn,
        starting each from the previous solution: a soft line goes from slack to taut without
        the jump in stiffness that makes Newton steps on a stiff slack line fail.
        """
        with self.sys.steady():
            res = self._solve_continued(x0, stages)
        if res.converged:
            try:
                _LAST[self.sys] = res.x.copy()
            except TypeError:        # a system that cannot be weakly referenced: no warm starts
                pass
        return res

    def _is_warm(self, x0: np.ndarray) -> bool:
        """x0 is the last equilibrium of this system (only a discrete state changed since)."""
        try:
            last = _LAST.get(self.sys)
        except TypeError:
            return False
        return last is not None and last.shape == x0.shape and np.array_equal(last, x0)

    def _solve_continued(self, x0: np.ndarray, stages: tuple[float, ...]) -> StaticResult:
        # the direct attempt may take long on a large structure that is far from equilibrium
        # (e.g. after blocks slipped), but is abandoned as soon as it stalls (see _solve)
        # merit of the globalisation: mass-weighted first, then plain accelerations; which of
        # the two converges directly depends on the structure (measured on the shipped scenes)
        # from a previous equilibrium the first step need not be strongly damped (Cascapedia after
        # its 18 blocks slip: 33 iterations instead of 70 with mu0 1e-3; 50 with 1e-2, 29 with
        # 1e-4, so only the order matters); a failure still falls back to the continuation below
        mu0 = 1e-3 if self._is_warm(x0) else 10.0
        for weighted in (True, False):
            self.weighted = weighted
            res = self._solve(x0, max_iter=100, mu0=mu0)
            if res.converged:
                return res
        seg = self.sys.structure.seg
        k0 = seg.k.copy()
        x = x0
        try:
            for s in stages:
                seg.k = k0 * s
                res = self._solve(x, max_iter=self.max_iter)
                x = res.x
        finally:
            seg.k = k0
        return StaticResult(res.x, res.residual, res.iterations, self.nfev, res.converged, res.floor)

    def _solve(self, x0: np.ndarray, max_iter: int, stall: int | None = None,
               mu0: float = 10.0) -> StaticResult:
        """Iterate from x0; with ``stall``, give up when the residual 2-norm has not fallen by
        10x over the last ``stall`` iterations (the caller then continues in stiffness).
        ``mu0`` [1/m] sets the first pseudo-time damping, mu = mu0 max(|r|, 1 m/s^2) [1/s^2]."""
        lay = self.layout
        x = x0.copy()
        x[lay.n_q:lay.s_z.start] = 0.0                      # at rest
        r = self.residual(x)
        rn = np.max(np.abs(r))
        mu = max(rn, 1.0) * mu0                             # cold start: strongly damped
        mu_min = 1e-10
        it = 0
        w = self._merit_weights()
        r2 = np.linalg.norm(w * r)
        n3 = 3 * self.Nn + 3 * self.B
        radius = self.step_limit               # trust radius on any displacement [m]
        it = 0
        r2_hist: list[float] = []
        floor = np.zeros(self.nr)        # from the last Jacobian: x moves little near the end
        stalled = False
        for it in range(1, max_iter + 1):
            if self._converged(r, floor, stalled):
                break
            r2_hist.append(r2)
            if stall and len(r2_hist) > stall and r2 > 0.1 * r2_hist[-stall - 1]:
                break
            J = self._jac(x, r)
            floor = self._roundoff_floor(J, x)
            try:
                dq = self._step(J, mu, r)
            except (RuntimeError, np.linalg.LinAlgError):    # singular: more pseudo-time damping
                mu = max(10.0 * mu, 1e-6)
                continue
            # limit the step: no point moves more than the trust radius, no body turns > 0.3 rad
            big = max(np.max(np.abs(dq[:n3])) / radius if n3 else 0.0,
                      np.max(np.abs(dq[n3:])) / 0.3 if self.B else 0.0)
            if big > 1.0:
                dq /= big
            xn = self._apply(x, dq)
            rv = self.residual(xn)
            rn_new, r2_new = np.max(np.abs(rv)), np.linalg.norm(w * rv)
            self.history.append((rn, mu, r2_new / max(r2, 1e-300)))
            if not np.isfinite(r2_new):
                radius *= 0.25; mu *= 8.0
                continue
            # a slack line falls freely: its residual (each node's net weight) stays the same
            # until the line tautens, so a step that does not raise it is progress; damping it
            # further would stall the fall (a straight, slack start such as single_line's)
            if r2_new <= r2:
                mu = max(mu_min, 0.3 * mu)
                radius = min(2.0 * radius, 10.0 * self.step_limit)
            else:
                mu *= 2.0
                radius = max(0.5 * radius, 1e-6)
            stalled = r2_new > 0.5 * r2
            x, r, rn, r2 = xn, rv, rn_new, r2_new
        return StaticResult(x, rn, it, self.nfev, self._converged(r, floor, stalled),
                            float(floor.max(initial=0.0)))


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of (B,4) quaternions."""
    w1, x1, y1, z1 = p.T
    w2, x2, y2, z2 = q.T
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=1)

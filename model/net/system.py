"""The net's equations of motion in first-order form, ``dx/dt = f(t, x)`` (paper §4).

Newton's law for every knot A^{k,α} (the paper's Kane equations for the coordinates of eq 38):
(m + m_a) a = F, with F the sum of

- line tensions: ``model.forces.springs.axial_springs`` on every segment (eq 7-10), tension
  only, damping c = ζ 2 sqrt(k m), exactly as the longline's main line;
- gravity and buoyancy of the lumped twine halves and the knot: (ρ V - m) g;
- fluid inertia (Froude-Krylov + added mass) (ρ V + m_a) ∂u_f/∂t, knots as spheres (Ca) and
  twines with their Ca (default 0, as the longline);
- hydrodynamic loads on the velocity relative to the fluid (current + waves at each knot):
  ``hydrodynamics = "morison"``: ``model.forces.drag.cylinder_drag`` on each half segment with
  fraction 1/4 at each knot end (eq 11-13, the longline's half segments; the half at a support
  is carried by the support and not applied) plus ``sphere_drag`` on the knots;
  ``hydrodynamics = "screen"``: the Løland screen force of ``model.net.screen`` on each mesh
  panel (four neighbouring points), a quarter to each corner knot (supports keep theirs); no
  twine or knot Morison drag then, since Løland's coefficients cover both.

Supports are points with prescribed positions and velocities (fixed, sinusoid, table) or FMI
inputs (driven), like the longline's anchors. No Python loop over knots, segments or panels.
The wave kinematics are evaluated at every knot whether it is above the instantaneous surface or
not, as for the longline (the shipped net stays submerged).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from model.environment import FluidEnvironment
from model.forces.drag import cylinder_drag, sphere_drag
from model.forces.springs import SpringState, axial_springs
from model.net.layout import NetLayout
from model.net.scene import NetScene
from model.net.screen import screen_force


@dataclass
class NetEvaluation:
    """Everything computed in one right-hand-side evaluation (outputs read from it)."""
    t: float
    dx: np.ndarray
    springs: SpringState
    point_force: np.ndarray      # (P, 3) force of all segments on each point [N]
    P: np.ndarray                # (P, 3) point positions [m]
    V: np.ndarray                # (P, 3) point velocities [m/s]
    hydro: np.ndarray            # (N, 3) drag (+ lift) applied to each knot [N]
    uf: np.ndarray               # fluid velocity [m/s]: (N, 3) at the knots (Morison) or
                                 # (P, 3) at every point (screen)


def _flat3(idx: np.ndarray) -> np.ndarray:
    """Indices of the x, y, z entries of points ``idx`` in a raveled (n, 3) array."""
    return (3 * np.asarray(idx, np.int64)[:, None] + np.arange(3)).ravel()


def _scatter(idx3: np.ndarray, F: np.ndarray, n: int) -> np.ndarray:
    """Sum of the rows of F (m, 3) at the points whose ``_flat3`` indices are idx3: (n, 3).
    One bincount over the raveled rows (each bin adds its rows in the same order as three
    per-component bincounts would: the same sums, bit for bit, a third of the calls)."""
    return np.bincount(idx3, F.ravel(), 3 * n).reshape(n, 3)


class NetSystem(FluidEnvironment):
    """Owns the layout, the environment and the support motion of a net scene."""

    def __init__(self, scene: NetScene) -> None:
        self.scene = scene
        self.asm = asm = NetLayout(scene)
        self._init_fluid(scene)
        net = scene.net
        self.N = N = asm.n_knots
        self.n = asm.n
        self.screen = net.hydrodynamics == "screen"
        self.solidity = net.solidity
        # discrete state: none (kept for the Simulator's get_state)
        self.slipped = np.zeros(0, bool)
        # one offset (and its rate) per edge, in EDGES order; the Simulator writes driven rows
        self.anchor_pos = np.zeros((len(asm.anchors), 3))
        self.anchor_vel = np.zeros((len(asm.anchors), 3))
        self._edge_motion = [a.spec for a in asm.anchors]
        # constant per-knot arrays
        self.node_mass_eff = asm.node_mass + asm.node_added
        self.node_weight = (self.rho * asm.node_volume - asm.node_mass) * self.g
        self.node_fluid_inertia = self.rho * asm.node_volume + asm.node_added
        sg = asm.seg
        # Morison half segments: (segment, knot) for every end that is a knot
        on_a, on_b = sg.a < N, sg.b < N
        self._end_seg = np.concatenate([np.nonzero(on_a)[0], np.nonzero(on_b)[0]])
        self._end_knot = np.concatenate([sg.a[on_a], sg.b[on_b]])
        e = self._end_seg     # per-end constants, gathered once
        self._end_const = (sg.diameter[e], sg.Cdt[e], sg.Cdn[e])
        self._a3, self._b3, self._end_knot3 = _flat3(sg.a), _flat3(sg.b), _flat3(self._end_knot)
        self._knot_d = np.full(N, asm.knot_drag_diameter)
        self._knot_cd = np.full(N, net.knot.Cd)
        self._has_knot_drag = asm.knot_drag_diameter > 0 and net.knot.Cd > 0
        # screen panels: corners and the knot corners that receive a quarter
        cells = asm.cells
        self._cells = cells
        corner = cells.ravel()
        on = corner < N
        self._cell_corner_knot = corner[on]
        self._cell_corner_cell = np.tile(np.arange(cells.shape[1]), 4)[on]
        self._cell_corner_knot3 = _flat3(self._cell_corner_knot)
        # supports that never move (fixed, free): their positions are computed once
        self._static_supports = all(e.support in ("fixed", "free") for e in self._edge_motion)
        self._support_cache: tuple[np.ndarray, np.ndarray] | None = None
        self.jac_sparsity = net_sparsity(self)
        self._colored = None
        from model.net.jacobian import NetJacobian
        self.jacobian = NetJacobian(self)    # also used by the static solver (acceleration)

    def edge_offsets(self, t: float) -> None:
        """Offsets d(t) and rates of the prescribed edges into anchor_pos/anchor_vel."""
        for i, e in enumerate(self._edge_motion):
            if e.support == "sinusoid":
                w = 2.0 * np.pi / e.period
                ph = w * t + np.radians(e.phase)
                self.anchor_pos[i] = np.asarray(e.amplitude) * np.sin(ph)
                self.anchor_vel[i] = np.asarray(e.amplitude) * w * np.cos(ph)
            elif e.support == "table":
                ts = np.asarray(e.times)
                D = np.asarray(e.displacements)
                self.anchor_pos[i] = [np.interp(t, ts, D[:, c]) for c in range(3)]
                j = int(np.searchsorted(ts, t, side="right")) - 1
                if 0 <= j < len(ts) - 1:
                    self.anchor_vel[i] = (D[j + 1] - D[j]) / (ts[j + 1] - ts[j])
                else:
                    self.anchor_vel[i] = 0.0
            elif e.support in ("fixed", "free"):
                self.anchor_pos[i] = 0.0
                self.anchor_vel[i] = 0.0
            # driven: rows written by the host (Simulator inputs)

    def supports(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions [m] and velocities [m/s] (S, 3) of all support points at time t."""
        if self._support_cache is not None:
            return self._support_cache
        self.edge_offsets(t)
        e = self.asm.support_edge
        out = self.asm.support_home + self.anchor_pos[e], self.anchor_vel[e]
        if self._static_supports:
            for a in out:
                a.setflags(write=False)     # shared by every later call
            self._support_cache = out
        return out

    # ------------------------------------------------------------------ right-hand side
    def fun(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.evaluate(t, x).dx

    def evaluate(self, t: float, x: np.ndarray) -> NetEvaluation:
        asm, sg, N = self.asm, self.asm.seg, self.N
        pos = x[asm.s_pos].reshape(N, 3)
        vel = x[asm.s_vel].reshape(N, 3)
        sp_pos, sp_vel = self.supports(t)
        P = np.concatenate([pos, sp_pos])
        V = np.concatenate([vel, sp_vel])
        # ---- axial springs on every segment (eq 7-10), the longline's code
        sp = axial_springs(P[sg.a], P[sg.b], V[sg.a], V[sg.b], sg.L0, sg.k, sg.c)
        f_a = sp.tension[:, None] * sp.tangent
        npt = asm.n_points
        Fp = _scatter(self._a3, f_a, npt) - _scatter(self._b3, f_a, npt)
        # ---- fluid: at the knots (Morison) or at every point (screen panels)
        if self.screen:
            uf_all, af_all = self.fluid(P, t)
            uf, af = uf_all[:N], af_all[:N]
            hydro = self._screen(P, V, uf_all)
        else:
            uf, af = self.fluid(pos, t)
            uf_all = uf
            hydro = self._morison(sp, uf, vel)
        Fn = Fp[:N] + hydro
        Fn[:, 2] += self.node_weight
        Fn += self.node_fluid_inertia[:, None] * af
        dx = np.empty_like(x)
        dx[asm.s_pos] = vel.ravel()
        dx[asm.s_vel] = (Fn / self.node_mass_eff[:, None]).ravel()
        return NetEvaluation(t, dx, sp, Fp, P, V, hydro, uf_all)

    def _morison(self, sp: SpringState, uf: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Half-segment drag at both knot ends (fraction 1/4, eq 11-13) and knot sphere drag."""
        N, s, kn = self.N, self._end_seg, self._end_knot
        u = uf - vel
        F = cylinder_drag(u[kn], sp.tangent[s], sp.length[s], *self._end_const, self.rho, 0.25)
        out = _scatter(self._end_knot3, F, N)
        if self._has_knot_drag:
            out += sphere_drag(u, self._knot_d, self._knot_cd, self.rho)
        return out

    def _screen(self, P: np.ndarray, V: np.ndarray, uf_all: np.ndarray) -> np.ndarray:
        """Løland screen force per panel, a quarter to each knot corner."""
        c = self._cells
        d1 = P[c[3]] - P[c[0]]
        d2 = P[c[2]] - P[c[1]]
        nrm = np.cross(d1, d2)
        two_area = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
        nhat = nrm / np.maximum(two_area, 1e-300)[:, None]
        urel = uf_all - V
        u = 0.25 * (urel[c[0]] + urel[c[1]] + urel[c[2]] + urel[c[3]])
        F = screen_force(u, nhat, 0.5 * two_area, self.solidity, self.rho)
        return _scatter(self._cell_corner_knot3, 0.25 * F[self._cell_corner_cell], self.N)

    # ------------------------------------------------------------------ solver protocol
    def jac(self, t: float, x: np.ndarray) -> sps.csc_matrix:
        """df/dx: analytic (``model.net.jacobian``) for Morison hydrodynamics; for the screen
        model a coloured forward-difference Jacobian with f(t, x) evaluated here.

        (The solvers' own coloured Jacobian takes its base value from the integrator's FSAL
        derivative, which after an SDIRK step is the z-form stage slope (Y - base)/(h gamma),
        not f(t, x); on this stiff, lightly damped net that difference (up to ~1e3 m/s^2)
        makes the difference quotients wrong by ~1e10 and Newton diverges at any step size.)
        """
        if not self.screen:
            return self.jacobian(t, x)
        if self._colored is None:
            from model.solvers.jacobian import ColoredJacobian
            self._colored = ColoredJacobian(self.fun, self.jac_sparsity)
        return self._colored(t, x)

    def second_order_layout(self) -> dict:
        """Knot positions and velocities (dq/dt = v) for ``model.solvers.second_order``."""
        return {"q": np.arange(self.asm.s_pos.start, self.asm.s_pos.stop),
                "v": np.arange(self.asm.s_vel.start, self.asm.s_vel.stop)}

    def after_step(self, t: float, x: np.ndarray) -> bool:
        return False

    def project(self, x: np.ndarray) -> np.ndarray:
        return x

    def component_name(self, i: int) -> str:
        return self.asm.component_name(i)


def net_sparsity(system: NetSystem) -> sps.csc_matrix:
    """Structural Jacobian pattern: knots coupled by a segment (or, screen model, by a panel)
    get dense 6x6 blocks between their position and velocity entries."""
    asm, N = system.asm, system.N
    sg = asm.seg
    pairs = [(sg.a, sg.b)]
    if system.screen:
        c = asm.cells
        for i in range(4):
            for j in range(i + 1, 4):
                pairs.append((c[i], c[j]))
    r = np.concatenate([np.arange(N)] + [p for p, q in pairs] + [q for p, q in pairs])
    s = np.concatenate([np.arange(N)] + [q for p, q in pairs] + [p for p, q in pairs])
    keep = (r < N) & (s < N)
    K = sps.csr_matrix((np.ones(int(keep.sum())), (r[keep], s[keep])), shape=(N, N))
    K.data[:] = 1.0
    full = sps.kron(np.ones((2, 2)), sps.kron(K, np.ones((3, 3))))
    full = sps.csc_matrix(full)
    full.data[:] = 1.0
    return full

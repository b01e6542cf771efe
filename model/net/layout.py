"""From a net scene to arrays: knots, support points, segments, panels and the state layout.

Knots A^{k,α} are numbered as the paper's eq 38, k fastest: knot j = n (α-1) + (k-1), so that
c_i^{kα} = q_{3n(α-1)+3(k-1)+i}. State x = [knot positions (3 N) | knot velocities (3 N)],
N = n ν. Points (what force elements refer to): knots 0..N-1, then the support points of the
edges that are not free, edge by edge in the order top (A^{0,α}), bottom (A^{n+1,α}),
left (A^{k,0}), right (A^{k,ν+1}).

The object also carries the attribute names the longline's ``StaticSolver`` and ``Simulator``
look for (``n_nodes``, ``bodies.n = 0``, ``seg``, ``P_body``, ``nodal``, ``blocks``, the state
slices, ``n_q``, ``anchors``), with no rigid body, nodal body or block.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.assembly import Segments
from model.net.scene import EDGES, EdgeSpec, NetScene, NetSpec


def knot_index(net: NetSpec, k: int, alpha: int) -> int:
    """0-based knot index of A^{k,α} (1-based k, α), eq 38 order."""
    return net.n * (alpha - 1) + (k - 1)


def knot_label(net: NetSpec, j: int) -> tuple[int, int]:
    """(k, α), 1-based, of knot index j."""
    return j % net.n + 1, j // net.n + 1


def _grid(net: NetSpec, k: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    p = net.placement
    sa, sk = net.spacing
    return (np.asarray(p.origin)[None] + np.asarray(alpha, float)[:, None] * sa * np.asarray(p.alpha_direction)[None]
            + np.asarray(k, float)[:, None] * sk * np.asarray(p.k_direction)[None])


def edge_grid(net: NetSpec, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(k, α) of the support points of an edge."""
    a = np.arange(1, net.nu + 1)
    k = np.arange(1, net.n + 1)
    return {"top": (np.zeros_like(a), a), "bottom": (np.full_like(a, net.n + 1), a),
            "left": (k, np.zeros_like(k)), "right": (k, np.full_like(k, net.nu + 1))}[name]


def nominal_points(net: NetSpec) -> dict[str, np.ndarray]:
    """Initial knot positions and the home positions of all supports (for scene checks)."""
    j = np.arange(net.n * net.nu)
    out = {"knot": _grid(net, j % net.n + 1, j // net.n + 1)}
    sup = [_grid(net, *edge_grid(net, e.name)) for e in net.edges if e.has_supports]
    out["support point"] = np.concatenate(sup) if sup else np.zeros((0, 3))
    return out


@dataclass
class EdgeSupports:
    """One edge as the Simulator sees an anchor: name, driven flag; plus its points."""
    name: str
    spec: EdgeSpec
    points: np.ndarray        # point indices of its supports (empty for a free edge)
    home: np.ndarray          # (m, 3) nominal positions [m]

    @property
    def driven(self) -> bool:
        return self.spec.driven

    @property
    def position(self) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)    # driven inputs are offsets from home


@dataclass
class _NoBodies:
    n: int = 0


class NetLayout:
    """All arrays of one net scene, and the index slices of the state vector."""

    def __init__(self, scene: NetScene) -> None:
        self.scene = scene
        net = self.net = scene.net
        env = scene.environment
        rho = env.density
        G = net.grouping
        n, nu = net.n, net.nu
        N = self.n_knots = self.n_nodes = n * nu
        j = np.arange(N)
        self.k_of = j % n + 1
        self.alpha_of = j // n + 1
        self.x0_knots = _grid(net, self.k_of, self.alpha_of)
        # ---- support points, edge by edge
        self.anchors: list[EdgeSupports] = []
        homes, nxt = [], N
        point_of: dict[tuple[int, int], int] = {(int(k), int(a)): int(i)
                                                for i, k, a in zip(j, self.k_of, self.alpha_of)}
        for e in net.edges:
            if e.has_supports:
                kk, aa = edge_grid(net, e.name)
                idx = np.arange(nxt, nxt + len(kk))
                nxt += len(kk)
                for i, k, a in zip(idx, kk, aa):
                    point_of[(int(k), int(a))] = int(i)
                home = _grid(net, kk, aa)
                homes.append(home)
            else:
                idx, home = np.zeros(0, int), np.zeros((0, 3))
            self.anchors.append(EdgeSupports(e.name, e, idx, home))
        self.point_of = point_of
        self.n_supports = nxt - N
        self.support_home = np.concatenate(homes) if homes else np.zeros((0, 3))
        self.support_edge = np.concatenate([np.full(len(a.points), i) for i, a in enumerate(self.anchors)]) \
            if self.n_supports else np.zeros(0, int)
        self.P_anchor = N
        self.P_body = self.P_block = self.n_points = nxt
        # ---- segments: transverse lines J^k (along α) then longitudinal lines L^α (along k)
        sa, sk = net.spacing
        tw = net.twine
        a_list, b_list, L_list, lab = [], [], [], []
        for k in range(1, n + 1):                         # J^k: A^{k,0} .. A^{k,ν+1}
            for a in range(0, nu + 1):
                p, q = point_of.get((k, a)), point_of.get((k, a + 1))
                if p is not None and q is not None:
                    a_list.append(p); b_list.append(q); L_list.append(sa)
                    lab.append(f"segment A^{{{k},{a}}}A^{{{k},{a + 1}}}")
        for a in range(1, nu + 1):                        # L^α: A^{0,α} .. A^{n+1,α}
            for k in range(0, n + 1):
                p, q = point_of.get((k, a)), point_of.get((k + 1, a))
                if p is not None and q is not None:
                    a_list.append(p); b_list.append(q); L_list.append(sk)
                    lab.append(f"segment A^{{{k},{a}}}A^{{{k + 1},{a}}}")
        S = len(a_list)
        L0 = np.array(L_list, float)
        EA = G * tw.EA
        mpl = G * tw.mass_per_length                      # equivalent line: G parallel twines
        vpl = G * tw.volume_per_length(rho)
        k_s = EA / L0
        c_s = tw.damping_ratio * 2.0 * np.sqrt(k_s * mpl * L0)
        self.seg = Segments(np.array(a_list, int), np.array(b_list, int), L0, k_s, c_s,
                            np.full(S, G * tw.diameter), np.full(S, tw.Cdn), np.full(S, tw.Cdt),
                            np.ones(S, bool), lab)
        self.n_segments = S
        # ---- knot masses: half of every segment at each knot end (supports carry theirs)
        half_m, half_v = 0.5 * mpl * L0, 0.5 * vpl * L0
        m = np.zeros(N); v = np.zeros(N)
        for end in (self.seg.a, self.seg.b):
            on = end < N
            m += np.bincount(end[on], half_m[on], N)
            v += np.bincount(end[on], half_v[on], N)
        kn = net.knot
        G2 = G * G
        self.knot_mass_only = G2 * kn.mass
        self.knot_volume_only = G2 * kn.volume
        self.twine_mass, self.twine_volume = m, v
        self.node_mass = m + self.knot_mass_only
        self.node_volume = v + self.knot_volume_only
        self.node_added = rho * (tw.Ca * v + kn.Ca * self.knot_volume_only)
        self.knot_drag_diameter = G * kn.diameter
        # submerged weight [N] of the half segments lumped at each support point (outputs)
        w_half = 0.5 * (mpl - rho * vpl) * env.gravity * L0
        P_sup = np.zeros(self.n_points)
        for end in (self.seg.a, self.seg.b):
            on = end >= N
            P_sup += np.bincount(end[on], w_half[on], self.n_points)
        self.support_half_weight = P_sup[N:]
        # ---- mesh panels for the screen model: cells whose four corners all exist
        c00, c10, c01, c11 = [], [], [], []
        for a in range(0, nu + 1):
            for k in range(0, n + 1):
                pts = [point_of.get(q) for q in ((k, a), (k + 1, a), (k, a + 1), (k + 1, a + 1))]
                if all(p is not None for p in pts):
                    c00.append(pts[0]); c10.append(pts[1]); c01.append(pts[2]); c11.append(pts[3])
        self.cells = np.array([c00, c10, c01, c11], int).reshape(4, -1)
        # ---- what the longline's static solver / simulator look for
        self.bodies = _NoBodies()
        self.nodal = _Empty(node=np.zeros(0, int), parent=np.zeros(0, int))
        self.blocks = _Empty(node=np.zeros(0, int), coulomb=np.zeros(0, bool), lift=np.zeros(0, bool))
        self.n_main = N
        self._layout()

    def _layout(self) -> None:
        N = self.n_knots
        self.s_pos = slice(0, 3 * N)
        self.s_rb = self.s_quat = slice(3 * N, 3 * N)
        self.n_q = 3 * N
        self.s_vel = slice(3 * N, 6 * N)
        self.s_vb = self.s_omega = self.s_z = slice(6 * N, 6 * N)
        self.n = 6 * N

    def initial_state(self) -> np.ndarray:
        x = np.zeros(self.n)
        x[self.s_pos] = self.x0_knots.ravel()
        return x

    def knot_name(self, j: int) -> str:
        return f"knot A^{{{int(self.k_of[j])},{int(self.alpha_of[j])}}}"

    def component_name(self, i: int) -> str:
        """The knot (paper's label A^{k,α}) state index i belongs to."""
        N = self.n_knots
        if not 0 <= i < 6 * N:
            return f"x[{i}]"
        return self.knot_name((i % (3 * N)) // 3)


class _Empty:
    def __init__(self, **arrays: np.ndarray) -> None:
        self.__dict__.update(arrays)


__all__ = ["EDGES", "EdgeSupports", "NetLayout", "edge_grid", "knot_index", "knot_label",
           "nominal_points"]

"""The compiled spring Jacobian (``model.compiled.springs.spring_jacobian``) against the numpy
functions of ``model.components.springs`` (``axial_springs``, ``axial_springs_jacobian``) and
the point-map products written out with numpy, on random segments, maps and selections."""
from __future__ import annotations

import numpy as np
import pytest

from model.compiled import springs as kernels
from model.components.springs import axial_springs, axial_springs_jacobian


def _segments(rng, S, P):
    a = rng.integers(0, P, S)
    b = (a + rng.integers(1, P, S)) % P
    pos, vel = rng.normal(size=(P, 3)) * 5.0, rng.normal(size=(P, 3))
    d = np.linalg.norm(pos[b] - pos[a], axis=1)
    L0 = d * rng.uniform(0.8, 1.2, S)          # about half of them slack
    k, c = rng.uniform(1e3, 1e6, S), rng.uniform(0.0, 1e3, S)
    return a, b, axial_springs(pos[a], pos[b], vel[a], vel[b], L0, k, c), k, c


def _maps(rng, P, w, plain):
    G, Gw = rng.normal(size=(P, 3, w)), rng.normal(size=(P, 3, w))
    G[plain], Gw[plain] = 0.0, 0.0
    G[plain, :, :3] = np.eye(3)
    return G, Gw


@pytest.mark.parametrize("w,capped", [(6, False), (6, True), (3, False)])
def test_spring_jacobian_equals_the_numpy_blocks(w, capped):
    rng = np.random.default_rng(7)
    S, P = 60, 25
    a, b, st, k, c = _segments(rng, S, P)
    if capped:
        st.capped = rng.random(S) < 0.3
    plain = rng.random(P) < 0.5
    G, Gw = _maps(rng, P, w, plain)
    Kp, Kv = axial_springs_jacobian(st, k, c)
    both = plain[a] & plain[b]
    sel, rest = np.flatnonzero(both), np.flatnonzero(~both)
    order = np.r_[rng.permutation(sel), rng.permutation(rest)]
    n, M = len(sel), len(rest)
    Kp1, Kv1 = np.full((n, 3, 3), np.nan), np.full((n, 3, 3), np.nan)
    XK, XC = np.full((4, M, w, w), np.nan), np.full((4, M, w, w), np.nan)
    cap = st.capped.view(np.uint8) if capped else np.empty(0, np.uint8)
    kernels.spring_jacobian(st.length, st.tangent, st.taut.view(np.uint8), st.tension, st.rel_vel,
                            k, c, cap, order, n, a, b, plain.astype(np.uint8), G, Gw, Kp1, Kv1, XK, XC)
    scale = np.abs(Kp).max()
    assert np.abs(Kp1 - Kp[order[:n]]).max() <= 1e-12 * scale
    assert np.abs(Kv1 - Kv[order[:n]]).max() <= 1e-12 * np.abs(Kv).max()
    s = order[n:]
    GT = np.swapaxes(G, 1, 2)
    for q, (i, j, sgn) in enumerate(((a, a, -1.0), (a, b, 1.0), (b, a, 1.0), (b, b, -1.0))):
        refK = sgn * GT[i[s]] @ (Kp[s] @ G[j[s]] + Kv[s] @ Gw[j[s]])
        refC = sgn * GT[i[s]] @ (Kv[s] @ G[j[s]])
        assert np.abs(XK[q] - refK).max() <= 1e-12 * np.abs(refK).max()
        assert np.abs(XC[q] - refC).max() <= 1e-12 * max(np.abs(refC).max(), 1.0)


def test_spring_jacobian_refuses_bad_inputs():
    rng = np.random.default_rng(1)
    S, P, w = 4, 5, 6
    a, b, st, k, c = _segments(rng, S, P)
    plain = np.zeros(P, np.uint8)
    G, Gw = _maps(rng, P, w, plain.astype(bool))
    args = (st.length, st.tangent, st.taut.view(np.uint8), st.tension, st.rel_vel, k, c,
            np.empty(0, np.uint8))

    def call(order, n, a=a, XK=None):
        M = len(order) - n
        XK = np.empty((4, M, w, w)) if XK is None else XK
        kernels.spring_jacobian(*args, order, n, a, b, plain, G, Gw, np.empty((n, 3, 3)),
                                np.empty((n, 3, 3)), XK, np.empty((4, M, w, w)))
    call(np.arange(S), 0)
    with pytest.raises(ValueError, match="order\\[1\\] = 4 is not a segment of 4"):
        call(np.array([0, 4]), 0)
    with pytest.raises(ValueError, match="ends are not points of 5"):
        call(np.arange(S), 0, a=np.array([0, 1, 9, 2]))
    with pytest.raises(ValueError, match="n_plain 5 of 4"):
        kernels.spring_jacobian(*args, np.arange(S), 5, a, b, plain, G, Gw, np.empty((5, 3, 3)),
                                np.empty((5, 3, 3)), np.empty((4, 0, w, w)), np.empty((4, 0, w, w)))
    with pytest.raises(ValueError, match="XK, XC"):
        call(np.arange(S), 0, XK=np.empty((4, S + 1, w, w)))
    with pytest.raises(ValueError, match="every segment array"):
        kernels.spring_jacobian(*args, np.arange(S), 0, a[:2], b, plain, G, Gw, np.empty((0, 3, 3)),
                                np.empty((0, 3, 3)), np.empty((4, S, w, w)), np.empty((4, S, w, w)))


"""The compiled Jacobian assembly (``model.compiled.assembly``) against its numpy reference,
and the System's reuse of its latest evaluation (``System.evaluation_at``).

The reference values are the numpy expressions ``model.jacobian`` uses on the numpy backend
(a gather, a sign and ``np.bincount`` for the block sums; a concatenation and a gather for the
CSR data), computed here on random inputs, empty inputs included. A reused evaluation must be
the one a fresh ``evaluate`` gives, bit for bit, and never outlive a change of the inputs.
"""
from __future__ import annotations

import numpy as np
import pytest

from model import compiled
from model.scene import load_scene, scene_from_dict
from model.simulator import Simulator

asm = compiled.assembly


def _sums_reference(values, vsrc, sign, tgt, n):
    v = values[vsrc]
    if sign is not None:
        v = v * sign
    return np.bincount(tgt, v, n)


@pytest.mark.parametrize("signed", [True, False])
def test_pair_sums_equal_bincount_bit_for_bit(signed):
    rng = np.random.default_rng(3)
    values = rng.normal(size=500) * 10.0 ** rng.integers(-6, 7, 500)
    E, n = 4000, 300
    vsrc = rng.integers(0, len(values), E)
    tgt = np.sort(rng.integers(0, n, E))
    sign = rng.choice([-1.0, 1.0, 0.5], E) if signed else None
    out = np.full(n, np.nan)          # stale content must be overwritten
    asm.pair_sums(values, vsrc, np.zeros(0) if sign is None else sign, tgt, out)
    ref = _sums_reference(values, vsrc, sign, tgt, n)
    # same entry order, same products: the same floating-point sums
    assert np.array_equal(out, ref)
    # unsorted targets too (the kernel does not rely on the order)
    perm = rng.permutation(E)
    asm.pair_sums(values, vsrc[perm], np.zeros(0) if sign is None else sign[perm], tgt[perm], out)
    assert np.array_equal(out, _sums_reference(values, vsrc[perm], None if sign is None else sign[perm],
                                               tgt[perm], n))
    # a target out of range is refused, never written past the end
    with pytest.raises(ValueError, match=r"\[0, 300\), got 300"):
        asm.pair_sums(values, vsrc, np.zeros(0), tgt + 1, out)
    with pytest.raises(ValueError, match=r"\[0, 300\)"):
        asm.pair_sums(values, vsrc, np.zeros(0), tgt - 1, out)


def test_pair_sums_empty_and_untouched_slots():
    out = np.full(5, 7.0)
    asm.pair_sums(np.zeros(0), np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), out)
    assert np.array_equal(out, np.zeros(5))
    asm.pair_sums(np.zeros(0), np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), np.zeros(0))
    # slots no entry targets are zero, a slot hit by +v and -v is exactly zero
    out = np.full(4, 7.0)
    asm.pair_sums(np.array([2.5]), np.array([0, 0]), np.array([1.0, -1.0]), np.array([2, 2]), out)
    assert np.array_equal(out, np.zeros(4))


def test_pair_sums_refuse_mismatched_lengths():
    with pytest.raises(ValueError, match="one entry per target"):
        asm.pair_sums(np.ones(3), np.array([0, 1]), np.zeros(0), np.array([0, 1, 2]), np.zeros(3))
    with pytest.raises(ValueError, match="one entry per target"):
        asm.pair_sums(np.ones(3), np.array([0, 1, 2]), np.ones(2), np.array([0, 1, 2]), np.zeros(3))


def _state_reference(Aq, Au, Xi, bcol, bj, Om, Qm, src):
    Xq = Aq[bcol, :, 3:] @ Xi[bj] if len(bcol) else np.zeros(0)   # (w = 3: no rotation columns)
    S = np.concatenate([Aq.ravel(), Xq.ravel(), Au.ravel(), Om.ravel(), Qm.ravel(), np.ones(1)])
    return S[src]


def _state_inputs(rng, U, w, K, B):
    Aq, Au = rng.normal(size=(U, w, w)) * 1e4, rng.normal(size=(U, w, w))
    Xi, Om, Qm = rng.normal(size=(B, 3, 4)), rng.normal(size=(B, 4, 4)), rng.normal(size=(B, 4, 3))
    bcol = rng.integers(0, U, K) if U else np.zeros(0, np.int64)
    bj = rng.integers(0, B, K) if B else np.zeros(0, np.int64)
    return Aq, Au, Xi, bcol, bj, Om, Qm


@pytest.mark.parametrize("U,w,K,B", [(40, 6, 12, 5), (30, 3, 0, 0), (0, 3, 0, 0), (1, 6, 1, 1)])
def test_state_data_equals_the_concatenated_gather(U, w, K, B):
    rng = np.random.default_rng(11)
    args = _state_inputs(rng, U, w, K, B)
    n_src = 2 * U * w * w + K * w * 4 + B * 28 + 1
    src = np.r_[rng.permutation(n_src), rng.integers(0, n_src, 50)]   # every source, some twice
    out = np.full(len(src), np.nan)
    asm.state_data(*args, src, out)
    ref = _state_reference(*args, src)
    assert np.all(np.isfinite(out))
    assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()
    # the plain copies (everything but the quaternion columns) are exact
    o1, o2 = U * w * w, U * w * w + K * w * 4
    copy = (src < o1) | (src >= o2)
    assert np.array_equal(out[copy], ref[copy])


def test_state_data_refuses_bad_shapes():
    rng = np.random.default_rng(1)
    Aq, Au, Xi, bcol, bj, Om, Qm = _state_inputs(rng, 4, 6, 2, 1)
    with pytest.raises(ValueError, match=r"\(U, w, w\)"):
        asm.state_data(Aq, Au[:3], Xi, bcol, bj, Om, Qm, np.zeros(2, np.int64), np.zeros(2))
    with pytest.raises(ValueError, match="out has 1 entries for 2 sources"):
        asm.state_data(Aq, Au, Xi, bcol, bj, Om, Qm, np.zeros(2, np.int64), np.zeros(1))
    n_src = 2 * 4 * 36 + 2 * 24 + 28     # the last source is the 1 of the kinematic rows
    with pytest.raises(ValueError, match=f"sources must lie in \\[0, {n_src}\\], got {n_src + 1}"):
        asm.state_data(Aq, Au, Xi, bcol, bj, Om, Qm, np.array([0, n_src + 1]), np.zeros(2))
    with pytest.raises(ValueError, match="got -1"):
        asm.state_data(Aq, Au, Xi, bcol, bj, Om, Qm, np.array([-1, 0]), np.zeros(2))
    with pytest.raises(ValueError, match="body 3 of 1"):
        asm.state_data(Aq, Au, Xi, bcol, np.array([0, 3]), Om, Qm, np.zeros(2, np.int64), np.zeros(2))
    A3 = rng.normal(size=(4, 3, 3))
    with pytest.raises(ValueError, match="w = 6"):
        asm.state_data(A3, A3, Xi, bcol, bj, Om, Qm, np.zeros(2, np.int64), np.zeros(2))


def _jacobian(backend: str, waves: bool = False):
    import tomllib
    raw = tomllib.loads(load_scene("test_problem").source)
    raw.setdefault("solver", {})["backend"] = backend
    if waves:
        raw["wave"] = {"theory": "airy", "height": 2.0, "period": 7.0}
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    return sim.system


def test_jacobian_uses_the_compiled_assembly_by_backend():
    fast, ref = _jacobian("compiled"), _jacobian("numpy")
    assert fast.jacobian.compiled and not ref.jacobian.compiled
    x = ref.initial_state()
    rng = np.random.default_rng(5)
    lay = ref.layout
    x[lay.s_vel] += rng.normal(scale=0.3, size=lay.s_vel.stop - lay.s_vel.start)
    x[lay.s_omega] += rng.normal(scale=0.2, size=lay.s_omega.stop - lay.s_omega.start)
    Jf, Jr = fast.jac(0.5, x), ref.jac(0.5, x)
    assert (Jf.indptr == Jr.indptr).all() and (Jf.indices == Jr.indices).all()
    assert np.abs(Jf.data - Jr.data).max() <= 1e-12 * np.abs(Jr.data).max()
    # each call returns its own matrix: an earlier one is not overwritten by a later call
    J1 = fast.jac(0.5, x)
    d1 = J1.data.copy()
    x2 = x.copy()
    x2[lay.s_vel] *= 2.0
    J2 = fast.jac(0.5, x2)
    assert np.array_equal(J1.data, d1) and not np.shares_memory(J1.data, J2.data)
    assert not np.shares_memory(J1.indices, J2.indices)


# ---------------------------------------------------------------- the reused evaluation
def _same_evaluation(a, b) -> bool:
    return (np.array_equal(a.dx, b.dx) and np.array_equal(a.point_force, b.point_force)
            and np.array_equal(a.springs.tension, b.springs.tension))


def test_evaluation_at_reuses_only_an_evaluation_of_the_same_inputs():
    s = _jacobian("numpy", waves=True)
    x = s.initial_state()
    x[s.layout.s_vel] += 0.1
    ev = s.evaluate(1.0, x)
    assert s.evaluation_at(1.0, x.copy()) is ev            # equal values, another array
    x2 = x.copy()
    x2[0] += 1e-9
    for t, xx in ((1.0 + 1e-12, x), (1.0, x2)):            # another time or state: fresh
        assert s.evaluation_at(t, xx) is not ev
    ev = s.evaluate(1.0, x)
    x[0] += 1e-9                        # the caller changed its array in place since
    assert s.evaluation_at(1.0, x) is not ev
    x[0] -= 1e-9
    # inputs and discrete state: each forgets it; the fresh evaluation equals a new one
    changes = [lambda: s.set_current(0.3, 10.0), lambda: s.set_discrete_state(s.discrete_state()),
               s.forget_evaluation]
    for change in changes:
        ev = s.evaluate(1.0, x)
        change()
        again = s.evaluation_at(1.0, x)
        assert again is not ev and _same_evaluation(again, s.evaluate(1.0, x))
    ev = s.evaluate(1.0, x)
    with s.steady():                    # the static solve's fluid: the current alone
        still = s.evaluation_at(1.0, x)
        assert still is not ev and not np.array_equal(still.dx, ev.dx)
    assert s.evaluation_at(1.0, x) is not still


def test_evaluation_at_after_a_current_change_is_the_new_current():
    s = _jacobian("numpy")
    x = s.initial_state()
    before = s.evaluate(0.0, x).dx.copy()
    s.set_current(0.8, 45.0)
    after = s.evaluation_at(0.0, x).dx
    assert not np.array_equal(before, after)
    assert np.array_equal(after, s.evaluate(0.0, x).dx)


def test_jacobian_from_a_reused_evaluation_equals_a_fresh_one():
    s = _jacobian("compiled")
    x = s.initial_state()
    x[s.layout.s_vel] += 0.2
    s.evaluate(0.3, x)                  # as the solver's f at a Newton iterate
    J_reused = s.jac(0.3, x)
    s.forget_evaluation()
    J_fresh = s.jac(0.3, x)
    assert np.array_equal(J_reused.data, J_fresh.data)
    assert np.array_equal(J_reused.indices, J_fresh.indices)


def test_outputs_after_advance_equal_a_fresh_evaluation_bitwise():
    import tomllib
    raw = tomllib.loads(load_scene("cascapedia").source)
    raw["wave"] = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    s = sim.system
    reused = []
    evaluation_at = s.evaluation_at

    def spy(t, x):
        last = s._last
        ev = evaluation_at(t, x)
        reused.append(last is not None and ev is last[0])
        return ev
    s.evaluation_at = spy
    t = 0.0
    for _ in range(3):
        sim.advance(t, 0.1)
        t = sim.t
        out = sim.outputs()
        s.forget_evaluation()
        fresh = sim.kind.compute_outputs(s, sim.x, sim.t)
        assert out.keys() == fresh.keys()
        assert all(out[k] == fresh[k] and type(out[k]) is type(fresh[k]) for k in out)
    assert any(reused)      # Cascapedia projects its quaternions: the outputs took the solver's f

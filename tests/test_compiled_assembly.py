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
from model.rigid import qrate_jacobian, xi_matrix
from model.simulator import Simulator

asm = compiled.assembly


def _sums_reference(values, vsrc, sign, tgt, n):
    v = values[vsrc]
    if sign is not None:
        v = v * sign
    return np.bincount(tgt, v, n)


NO_NEG = np.zeros(0, np.int8)         # PairSums' sign flags: none (all +1)


def i32(a) -> np.ndarray:
    """An index array of the compiled assembly's type."""
    return np.asarray(a, dtype=np.int32)


def _first_split(tgt):
    """Entry order of a Pattern's compiled sums: each target's first entry, then the others."""
    first = np.r_[True, tgt[1:] != tgt[:-1]]
    return np.r_[np.flatnonzero(first), np.flatnonzero(~first)], int(first.sum())


def sums(arrays, src, neg, tgt, n_first, out) -> None:
    asm.PairSums(src, neg, tgt, n_first)(arrays, out)


@pytest.mark.parametrize("signed", [True, False])
def test_pair_sums_equal_bincount_bit_for_bit(signed):
    rng = np.random.default_rng(3)
    values = rng.normal(size=500) * 10.0 ** rng.integers(-6, 7, 500)
    E, n = 4000, 300
    vsrc = rng.integers(0, len(values), E).astype(np.int32)
    tgt = np.sort(rng.integers(0, n // 2, E) * 2).astype(np.int32)       # odd slots: no entry
    sign = rng.choice([-1.0, 1.0], E) if signed else None
    order, n_first = _first_split(tgt)
    out = np.full(n, np.nan)          # stale content of a hit slot must be overwritten
    neg = NO_NEG if sign is None else (sign[order] < 0).astype(np.int8)
    plan = asm.PairSums(vsrc[order], neg, tgt[order], n_first)
    plan([values], out)
    ref = _sums_reference(values, vsrc, sign, tgt, n)
    hit = np.zeros(n, bool)
    hit[tgt] = True
    # same entry order per target, same products: the same floating-point sums
    assert np.array_equal(out[hit], ref[hit])
    assert np.isnan(out[~hit]).all() and (~hit).any()      # slots no entry targets: untouched
    # the plan keeps its own read-only indices: changing the caller's arrays changes nothing
    again = np.full(n, np.nan)
    vsrc[:] = 0
    plan([values], again)
    assert np.array_equal(again, out, equal_nan=True) and not plan.src.flags.writeable
    # a target out of range is refused, never written past the end
    with pytest.raises(ValueError, match=r"\[0, 300\), got 300"):
        sums([values], vsrc, NO_NEG, tgt + 2, 0, out)
    assert plan.t_max == tgt.max()
    with pytest.raises(ValueError, match=rf"\[0, {plan.t_max}\), got {plan.t_max}"):
        plan([values], out[:plan.t_max])
    with pytest.raises(ValueError, match="targets must be >= 0, got -2"):
        sums([values], vsrc, NO_NEG, tgt - 2, 0, out)


def test_pair_sums_empty_and_cancelling_entries():
    out = np.full(5, 7.0)
    sums([np.zeros(0)], i32([]), NO_NEG, i32([]), 0, out)
    assert np.array_equal(out, np.full(5, 7.0))
    sums([], i32([]), NO_NEG, i32([]), 0, np.zeros(0))
    # a slot hit by +v and -v is exactly zero, the others keep their content
    out = np.full(4, 7.0)
    sums([np.array([2.5])], i32([0, 0]), np.array([0, 1], np.int8), i32([2, 2]), 1, out)
    assert np.array_equal(out, [7.0, 7.0, 0.0, 7.0])


@pytest.mark.parametrize("signed", [True, False])
def test_pair_sums_read_the_block_arrays_as_their_concatenation(signed):
    # the groups' arrays as made (several, different shapes): sources numbered array << 24 |
    # entry, the same sums as over the concatenated vector, bit for bit
    rng = np.random.default_rng(5)
    arrays = [rng.normal(size=shape) for shape in ((7, 3, 3), (40,), (2, 6, 6), (5, 1, 1))]
    values = np.concatenate([a.ravel() for a in arrays])
    offs = np.cumsum([0] + [a.size for a in arrays])
    E, n = 3000, 200
    vsrc = rng.integers(0, len(values), E)
    tgt = np.sort(rng.integers(0, n, E)).astype(np.int32)
    sign = rng.choice([-1.0, 1.0], E) if signed else None
    order, n_first = _first_split(tgt)
    k = np.searchsorted(offs, vsrc, side="right") - 1
    src = i32((k << asm.SRC_SHIFT) | (vsrc - offs[k]))
    out = np.zeros(n)
    neg = NO_NEG if sign is None else (sign[order] < 0).astype(np.int8)
    plan = asm.PairSums(src[order], neg, tgt[order], n_first)
    plan(arrays, out)
    hit = np.zeros(n, bool)
    hit[tgt] = True
    assert np.array_equal(out[hit], _sums_reference(values, vsrc, sign, tgt, n)[hit])
    # each array must hold the entries its sources name; the arrays must all be there
    assert list(plan.need) == [max(int(s) & 0xFFFFFF for s in src if s >> asm.SRC_SHIFT == a) + 1
                               for a in range(4)]
    short = list(arrays)
    short[1] = arrays[1][:int(plan.need[1]) - 1].copy()
    with pytest.raises(ValueError, match=r"outside the 4 arrays \(entry"):
        plan(short, out)
    with pytest.raises(ValueError, match="outside the 3 arrays"):
        plan(arrays[:3], out)
    bad = src.copy()
    bad[0] = asm.MAX_ARRAYS << asm.SRC_SHIFT        # array 127: one past the 127 allowed
    with pytest.raises(ValueError, match="at most 127 arrays"):
        sums(arrays, bad, NO_NEG, tgt, 0, out)
    with pytest.raises(ValueError, match="is negative"):
        sums(arrays, i32([-1]), NO_NEG, i32([0]), 1, out)
    with pytest.raises(ValueError, match="C-contiguous float64"):
        sums([arrays[0], arrays[1][::2]], i32([1 << asm.SRC_SHIFT]), NO_NEG, i32([0]), 1, out)


def test_pair_sums_refuse_mismatched_lengths():
    with pytest.raises(ValueError, match="one entry per target"):
        sums([np.ones(3)], i32([0, 1]), NO_NEG, i32([0, 1, 2]), 0, np.zeros(3))
    with pytest.raises(ValueError, match="one entry per target"):
        sums([np.ones(3)], i32([0, 1, 2]), np.ones(2, np.int8), i32([0, 1, 2]), 0, np.zeros(3))
    with pytest.raises(ValueError, match=r"n_first must lie in \[0, 3\], got 4"):
        sums([np.ones(3)], i32([0, 1, 2]), NO_NEG, i32([0, 1, 2]), 4, np.zeros(3))


@pytest.mark.parametrize("U,K,B", [(40, 12, 5), (1, 1, 1), (7, 0, 3), (0, 0, 0)])
def test_quaternion_terms_equal_model_rigid(U, K, B):
    rng = np.random.default_rng(11)
    Aq = rng.normal(size=(U, 6, 6)) * 1e4
    quat = rng.normal(size=(B, 4))
    quat /= np.linalg.norm(quat, axis=1)[:, None] if B else 1.0
    omega = rng.normal(size=(B, 3))
    bcol, bj = rng.integers(0, max(U, 1), K), rng.integers(0, max(B, 1), K)
    out = np.full(K * 24 + 28 * B + 1, np.nan)
    asm.quaternion_terms(Aq, quat, omega, bcol, bj, out)
    Xq = Aq[bcol, :, 3:] @ xi_matrix(quat)[bj] if K else np.zeros(0)
    Om, Qm = qrate_jacobian(quat, omega)
    ref = np.concatenate([Xq.ravel(), Om.ravel(), Qm.ravel(), np.ones(1)])
    assert np.abs(out - ref).max() <= 1e-12 * max(np.abs(ref).max(), 1.0)
    assert np.array_equal(out[K * 24:], ref[K * 24:])     # Om, Qm and the 1: exact


def test_quaternion_terms_refuse_bad_shapes():
    Aq, q, w = np.zeros((4, 6, 6)), np.ones((2, 4)), np.zeros((2, 3))
    i = np.array([0, 1])
    with pytest.raises(ValueError, match="out has 10 entries for 105"):
        asm.quaternion_terms(Aq, q, w, i, i, np.zeros(10))
    with pytest.raises(ValueError, match="pair 4 of 4, body 1 of 2"):
        asm.quaternion_terms(Aq, q, w, np.array([0, 4]), i, np.zeros(105))
    with pytest.raises(ValueError, match="w = 6"):
        asm.quaternion_terms(np.zeros((4, 3, 3)), q, w, i, i, np.zeros(2 * 12 + 57))
    with pytest.raises(ValueError, match="omega"):
        asm.quaternion_terms(Aq, q, w[:1], i, i, np.zeros(105))


def test_row_gather_equals_a_scaled_gather():
    rng = np.random.default_rng(2)
    n, V = 30, 200
    counts = rng.integers(0, 8, n)
    indptr = np.r_[0, np.cumsum(counts)].astype(np.int32)
    src = rng.integers(0, V, indptr[-1]).astype(np.int32)
    values, scale = rng.normal(size=V), rng.uniform(0.1, 3.0, n)
    out = np.full(len(src), np.nan)
    asm.row_gather(values, scale, indptr, src, out)
    assert np.array_equal(out, np.repeat(scale, counts) * values[src])
    with pytest.raises(ValueError, match="row pointer"):
        asm.row_gather(values, scale, indptr[:-1], src, out)
    with pytest.raises(ValueError, match=f"sources must lie in \\[0, {V}\\), got {V}"):
        asm.row_gather(values, scale, indptr, i32(np.r_[src[:-1], V]), out)
    bad = indptr.copy()
    bad[5] = -3
    with pytest.raises(ValueError, match="indptr"):
        asm.row_gather(values, scale, bad, src, out)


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
    # the structure is shared, read-only: changing it in place is refused, not propagated
    assert not J1.indices.flags.writeable and not J1.indptr.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        J1.indices[0] = 1
    J1.data[:] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        J1.eliminate_zeros()
    assert fast.jac(0.5, x2).nnz == J2.nnz          # the next matrix has the full structure
    # a copy (as the solvers' hand-over makes) is an ordinary matrix
    C = J2.copy()
    C.eliminate_zeros()
    assert C.nnz <= J2.nnz and J2.nnz == len(J2.indices)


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


def test_jacobian_on_the_kernels_views_equals_one_on_copies():
    """A Jacobian at the state the one-kernel f has just evaluated reads that evaluation as
    read-only views of the kernel's buffers (``System.evaluation_view``), not kept as the
    System's latest evaluation: the same Jacobian, bit for bit, as one from the copied
    evaluation (``evaluation_at``), in waves with rigid bodies."""
    s = _jacobian("compiled", waves=True)
    x = s.initial_state()
    x[s.layout.s_vel] += 0.2
    rhs = s.compiled_rhs()
    assert rhs is not None
    s.forget_evaluation()
    rhs.fun(0.3, x)                     # as the solver's f at a Newton iterate
    ev = s.evaluation_view(0.3, x)
    assert not ev.dx.flags.writeable and not ev.springs.tension.flags.writeable
    assert np.shares_memory(ev.dx, rhs.last_evaluation(0.3, x, False)[1])
    K_views, C_views, _ = s.jacobian.reduced(0.3, x, ev)
    copied = s.evaluation_at(0.3, x)     # a new, copied evaluation: the views were not kept
    assert copied is not ev and copied.dx.flags.writeable and not np.shares_memory(copied.dx, ev.dx)
    K_copies, C_copies, _ = s.jacobian.reduced(0.3, x, copied)     # from the copies
    assert np.array_equal(K_views.data, K_copies.data) and np.array_equal(C_views.data, C_copies.data)
    assert s.evaluation_view(0.3, x) is copied
    # the views follow the kernel's next evaluation: they are for a Jacobian made right away
    x2 = x.copy()
    x2[s.layout.s_vel] += 0.1
    rhs.fun(0.3, x2)
    assert not np.array_equal(ev.dx, copied.dx)


def test_outputs_after_advance_equal_a_fresh_evaluation_bitwise():
    import tomllib
    raw = tomllib.loads(load_scene("cascapedia").source)
    raw["wave"] = {"theory": "stokes2", "height": 3.0, "period": 8.5, "direction": 67.5}
    sim = Simulator(scene_from_dict(raw))
    sim.initialize(0.0)
    s = sim.system
    reused = []
    evaluation_view = s.evaluation_view

    def spy(t, x):          # reused: the one-kernel f's buffers hold (t, x), no new evaluation
        if s.evaluation_view is spy:
            reused.append(s.compiled_rhs().holds(t, x))
        return evaluation_view(t, x)
    s.evaluation_view = spy
    t = 0.0
    for _ in range(3):
        sim.advance(t, 0.1)
        t = sim.t
        out = sim.outputs()
        s.forget_evaluation()
        s.evaluation_view = evaluation_view
        fresh = sim.kind.compute_outputs(s, sim.x, sim.t)
        s.evaluation_view = spy
        assert out.keys() == fresh.keys()
        assert all(out[k] == fresh[k] and type(out[k]) is type(fresh[k]) for k in out)
    # Cascapedia projects its quaternions: the solver's f at the projected state, which the
    # blocks' discrete update and the outputs read
    assert reused and all(reused)


def test_index32_refuses_indices_beyond_int32():
    from model.jacobian_blocks import index32
    a = index32(np.array([0, 5, 2**31 - 1], np.int64))
    assert a.dtype == np.int32 and a.flags.c_contiguous and a.tolist() == [0, 5, 2**31 - 1]
    with pytest.raises(ValueError, match="beyond int32"):
        index32(np.array([0, 2**31]))

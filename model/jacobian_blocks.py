"""Block collection and cached sparse patterns of the analytic Jacobian.

:class:`Blocks` gathers batches of small dense blocks between components (node: 3 reduced
DOFs, body: 6); :class:`Pattern` holds the index arrays that sum them into one w x w block per
coupled component pair (w = 6 with rigid bodies, 3 without) and scatter those into CSR results,
built once per pattern (see :mod:`model.jacobian`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sps

from model import compiled

K_, C_ = 0, 1            # block kinds: dQ/dq (stiffness) and dQ/du (damping)
MAX_PATTERNS = 8        # slip states seen in one run are few; bound the cache anyway


def _grid(*shape: int) -> list[np.ndarray]:
    """Flattened index grids of an array of ``shape`` (one array per axis)."""
    return [g.ravel() for g in np.indices(shape)]


class Blocks:
    """Jacobian blocks of one evaluation. ``add(kind, ci, cj, M, sign, r0, c0)`` puts
    ``sign * M[s]`` (S, a, b) at rows r0.., columns c0.. of the w x w block of the component
    pair (ci[s], cj[s]); entries of a fixed point (component -1) or on a node's padding DOFs
    3..5 (scenes with rigid bodies) are dropped. ``sign`` (+1 or -1) or a tuple of n such signs:
    M added n times, the k-th time with sign[k] at the pairs ci[k S:(k+1) S], cj[...] (ci, cj of
    n S). An array added several times (other signs or targets) is stored once."""

    def __init__(self, discrete_key: bytes = b"") -> None:
        #: the System's discrete state the blocks were collected in (it selects the pattern)
        self.discrete_key = discrete_key
        self.values: list[np.ndarray] = []     # the stored arrays, in offset order
        self._keep: list[np.ndarray] = []       # the arrays as added: their ids stay unique
        self._offset: dict[int, int] = {}
        self.size = 0
        #: whether an added array was copied to store it (not C-contiguous float64): the stored
        #: values are then not the group's arrays (a compiled step chain needs them to be)
        self.copied = False
        self.meta: list[tuple] = []
        self._pairs: list[tuple] = []           # (ci, cj) of each add, as given

    def add(self, kind: int, ci, cj, M: np.ndarray, sign: float | tuple = 1.0, r0: int = 0,
            c0: int = 0) -> None:
        off = self._offset.get(id(M))
        if off is None:
            off = self._offset[id(M)] = self.size
            # C-contiguous float64 as stored (the compiled sums read the arrays themselves);
            # ``_keep`` holds M itself, so its id stays unique while these blocks live
            stored = np.ascontiguousarray(M, dtype=float)
            self.copied |= stored is not M
            self.values.append(stored)
            self._keep.append(M)
            self.size += M.size
        S, a, b = M.shape
        signs = (float(sign),) if not isinstance(sign, tuple) else sign
        self.meta.append((kind, S, a, b, r0, c0, signs, off))
        # the components are read only when a pattern is built (rarely): not converted here
        self._pairs.append((ci, cj))

    @property
    def comps(self) -> list[np.ndarray]:
        """ci and cj of every add as int64 (S,) arrays (a scalar broadcast), in add order."""
        out = []
        for (ci, cj), m in zip(self._pairs, self.meta):
            S = m[1] * len(m[6])
            for c in (ci, cj):
                c = np.asarray(c, np.int64)
                out.append(c if c.shape == (S,) else np.broadcast_to(c, (S,)))
        return out

    def key(self) -> tuple:
        """Everything the pattern depends on: the layout of the adds and their components."""
        return tuple(self.meta), np.concatenate(self.comps).tobytes()

    def key_meta(self) -> tuple:
        """The layout of the adds (kinds, sizes, offsets, signs) without the components."""
        return tuple(self.meta)

    def vector(self) -> np.ndarray:
        return np.concatenate([M.ravel() for M in self.values])


@dataclass
class JacobianContext:
    """What a group's ``add_jacobian`` reads besides the evaluation: the point maps and the
    collector. ``owner`` (P,) component of each point (-1: a fixed point), ``G`` (P,3,w)
    position map (also the velocity map), ``Gw`` (P,3,w) rotation term of the velocity map,
    ``plain`` (P,) a node or fixed point (G = [I 0], Gw = 0: no product needed). ``bound``:
    the one-kernel f whose buffers the evaluation's arrays are (they stay in place, and so do
    the maps: a group may keep compiled kernels bound to them, ``ElementGroup.jacobian_steps``),
    else None (bind for this call only)."""
    owner: np.ndarray
    G: np.ndarray
    Gw: np.ndarray
    plain: np.ndarray
    blocks: Blocks
    bound: Any = None


class Pattern:
    """Index arrays of one block pattern: the ``Blocks`` values -> one w x w sum per coupled
    component pair (``vsrc``, ``sign``, ``tgt``: a gather and a ``bincount``), and those sums
    -> the CSR entries of df/dx (``csr``) and of the reduced matrices (``reduced_csr``)."""

    def __init__(self, jac: Any, blocks: Blocks) -> None:
        Nn, Nc, ndof, w = jac.Nn, jac.Nc, jac.ndof, jac.w
        self.meta = list(blocks.meta)       # the layout of the adds it was built for
        comps = np.concatenate(blocks.comps)
        K, P, R, C, V, G = [], [], [], [], [], []
        pos = 0
        for kind, S, a, b, r0, c0, signs, off in blocks.meta:
            n = S * len(signs)                  # the block array added len(signs) times
            ci, cj = comps[pos:pos + n], comps[pos + n:pos + 2 * n]
            pos += 2 * n
            s, r, c = _grid(n, a, b)
            i, j = ci[s], cj[s]
            ok = (i >= 0) & (j >= 0)
            ok &= (r + r0 < ndof[np.maximum(i, 0)]) & (c + c0 < ndof[np.maximum(j, 0)])
            K.append(np.full(ok.sum(), kind)); P.append(i[ok] * Nc + j[ok])
            R.append(r[ok] + r0); C.append(c[ok] + c0)
            V.append((off + ((s % S) * a + r) * b + c)[ok])
            G.append(np.asarray(signs, float)[s // S][ok])
        keys, pid = np.unique(np.concatenate(P), return_inverse=True)
        U = self.U = len(keys)
        tgt = ((np.concatenate(K) * U + pid) * w + np.concatenate(R)) * w + np.concatenate(C)
        order = np.argsort(tgt, kind="stable")      # ordered targets: cache-friendly sums
        tgt, vsrc, sign = tgt[order], np.concatenate(V)[order], np.concatenate(G)[order]
        self.tgt, self.vsrc = tgt, vsrc
        self.sign = None if np.all(sign == 1.0) else sign
        self.nsum = 2 * U * w * w
        # the compiled sums: each target's first entry (stored), then every target's second
        # (added), its third ...: no two entries of a pass hit one slot, so the adds do not wait
        # on each other (sorted by target, a net's ~3 entries per slot chain their stores), and
        # each slot still sums its entries in their order. The slots no entry targets stay zero
        # in the buffer ``work`` (_state_csr).
        first = np.r_[True, tgt[1:] != tgt[:-1]] if len(tgt) else np.zeros(0, bool)
        rank = np.arange(len(tgt)) - np.flatnonzero(first)[np.cumsum(first) - 1]
        split = np.lexsort((tgt, rank))
        if self.sign is not None and not np.all(np.abs(sign) == 1.0):
            raise ValueError("Blocks.add: signs are +1 or -1 (the compiled sums take a flag)")
        src = array_sources(blocks.meta, vsrc[split])
        #: the compiled sums (``model.compiled.assembly.PairSums``, checked once), None without
        self.sums = None if src is None else compiled.assembly.PairSums(
            src, np.zeros(0, np.int8) if self.sign is None else (sign[split] < 0).astype(np.int8),
            index32(tgt[split]), int(first.sum()))
        self.ci, self.cj = keys // Nc, keys % Nc
        self.brow = np.flatnonzero(self.ci >= Nn); self.bi = self.ci[self.brow] - Nn
        self.bcol = np.flatnonzero(self.cj >= Nn); self.bj = self.cj[self.bcol] - Nn
        bodies = Nn + np.arange(jac.B)
        self.bdiag = np.searchsorted(keys, bodies * Nc + bodies)
        if jac.B and not np.array_equal(keys[self.bdiag], bodies * Nc + bodies):
            raise RuntimeError("a body without its diagonal block")
        self._state_csr(jac)
        self._reduced = None
        self.row_scale: np.ndarray | None = None    # 1/m per pair row (nodes-only scenes)

    def _state_csr(self, jac: Any) -> None:
        """CSR of df/dx: value sources in [Aq | Au | Aq rot @ Xi | Om | Qm | 1]; ``work`` holds
        them for the compiled assembly (the pair sums first, zero where no entry targets)."""
        lay, U, B, w = jac.sys.layout, self.U, jac.B, jac.w
        rows_m, q_m, u_m = jac.state_maps()
        I, J, S = [], [], []
        p, r, c = _grid(U, w, 3)                                     # position columns
        I.append(rows_m[self.ci[p], r]); J.append(q_m[self.cj[p], c]); S.append((p * w + r) * w + c)
        o = U * w * w
        p, r, c = _grid(U, w, w)                                     # velocity columns
        I.append(rows_m[self.ci[p], r]); J.append(u_m[self.cj[p], c]); S.append(o + (p * w + r) * w + c)
        o += U * w * w
        k, r, c = _grid(len(self.bcol), w, 4)                        # quaternion columns
        I.append(rows_m[self.ci[self.bcol[k]], r]); J.append(q_m[self.cj[self.bcol[k]], 3 + c])
        S.append(o + (k * w + r) * 4 + c)
        o += len(self.bcol) * w * 4
        j, r, c = _grid(B, 4, 4)
        qs = lay.s_quat.start + 4 * j
        I.append(qs + r); J.append(qs + c); S.append(o + (j * 4 + r) * 4 + c)
        o += B * 16
        j, r, c = _grid(B, 4, 3)
        I.append(lay.s_quat.start + 4 * j + r); J.append(lay.s_omega.start + 3 * j + c)
        S.append(o + (j * 4 + r) * 3 + c)
        o += B * 12
        for a, b in ((lay.s_pos, lay.s_vel), (lay.s_rb, lay.s_vb)):   # kinematic rows: ones
            I.append(np.arange(a.start, a.stop)); J.append(np.arange(b.start, b.stop))
            S.append(np.full(a.stop - a.start, o))
        I, J, S = np.concatenate(I), np.concatenate(J), np.concatenate(S)
        ok = (I >= 0) & (J >= 0)                                     # node padding slots
        self.csr = csr_structure(I[ok], J[ok], S[ok], lay.n, lay.n)
        self.work = np.zeros(o + 1)
        self.work[o] = 1.0

    def reduced_csr(self, jac: Any) -> tuple:
        """CSR (nr x nr) structure of the reduced matrices; sources in a (U,w,w) array."""
        if self._reduced is None:
            d, w = jac.dof_table(), jac.w
            p, r, c = _grid(self.U, w, w)
            I, J = d[self.ci[p], r], d[self.cj[p], c]
            ok = (I >= 0) & (J >= 0)
            self._reduced = csr_structure(I[ok], J[ok], ((p * w + r) * w + c)[ok], jac.nr, jac.nr)
        return self._reduced


def array_sources(meta: list[tuple], vsrc: np.ndarray) -> np.ndarray:
    """The compiled sums' sources (``model.compiled.assembly.PairSums``): each offset of
    ``vsrc`` in the stored arrays concatenated, as the array's number << 24 | its entry there
    (int32); ValueError where the arrays are too many or one too large for that; None without
    the compiled kernels (the numpy sums take ``vsrc``)."""
    assembly = compiled.assembly
    if assembly is None:
        return None
    starts = sorted({m[7]: m[1] * m[2] * m[3] for m in meta}.items())
    offs = np.array([o for o, _ in starts], np.int64)
    sizes = np.array([n for _, n in starts], np.int64)
    shift = assembly.SRC_SHIFT
    if len(starts) > assembly.MAX_ARRAYS or (len(sizes) and sizes.max() >= 1 << shift):
        raise ValueError(f"Jacobian blocks: {len(starts)} arrays of up to {sizes.max()} values, beyond "
                         f"the compiled sums' {assembly.MAX_ARRAYS} arrays of < 2^{shift} values")
    a = np.searchsorted(offs, vsrc, side="right") - 1
    return index32((a << shift) | (vsrc - offs[a]))


def index32(a: np.ndarray) -> np.ndarray:
    """An index array as C-contiguous int32: the compiled assembly's and scatter's index type
    (half the memory traffic of int64; the Jacobian is memory-bound in a run)."""
    if a.size and (a.max() > np.iinfo(np.int32).max or a.min() < np.iinfo(np.int32).min):
        raise ValueError("index array beyond int32: a system too large for the compiled assembly")
    return np.ascontiguousarray(a, dtype=np.int32)


def csr_structure(I: np.ndarray, J: np.ndarray, S: np.ndarray, n: int, m: int | None = None) -> tuple:
    """(indices, indptr, source of each entry, shape (n, m or n), template matrix) in CSR
    order; entries must be unique."""
    order = np.lexsort((J, I))
    I, J = I[order], J[order]
    if np.any((I[1:] == I[:-1]) & (J[1:] == J[:-1])):
        raise RuntimeError("duplicate Jacobian entries")
    indptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.bincount(I, minlength=n), out=indptr[1:])
    indices, shape = J.astype(np.int32), (n, n if m is None else m)
    template = sps.csr_matrix((np.zeros(len(indices)), indices.copy(), indptr.copy()), shape=shape)
    # checked once here (sorted, no duplicates), kept with the matrix; the index arrays are
    # shared by every matrix of this structure, so read-only: a caller that would change a
    # structure in place (eliminate_zeros ...) gets an error, not another matrix's structure
    if not (template.has_sorted_indices and template.has_canonical_format):
        raise RuntimeError("a Jacobian structure not in canonical CSR form")
    template.indices.flags.writeable = template.indptr.flags.writeable = False
    return indices, indptr, index32(S[order]), shape, template


def csr_from_structure(structure: tuple, data: np.ndarray) -> sps.csr_matrix:
    """The CSR matrix of a :func:`csr_structure` with its values ``data`` (in CSR order): the
    structure's template with ``data``, without scipy's constructor checks (~10 us a call),
    which the structure passed once."""
    template = structure[4]
    if len(data) != len(template.indices):
        raise ValueError(f"{len(data)} values for a structure of {len(template.indices)} entries")
    J = object.__new__(type(template))
    J.__dict__.update(template.__dict__)
    J.data = data
    return J

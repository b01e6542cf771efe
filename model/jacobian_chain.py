"""The analytic Jacobian as compiled steps (:mod:`model.jacobian` makes them): a
:class:`StepChainPlan` runs the groups' kernels bound to the one-kernel f's buffers, the pair
sums, the body rows and the quaternion columns in one compiled call; a :class:`NativeJacobian`
adds the CSR gather and hands the whole Jacobian to sdirk's compiled steps, which call it
without Python (``model.compiled.esdirk``)."""
from __future__ import annotations

from typing import Any

import numpy as np

from model import compiled
from model.jacobian_blocks import Pattern, csr_from_structure


class StepChainPlan:
    """A Jacobian as one compiled call (``model.compiled.assembly.StepChain``): the groups'
    kernels, the pair sums, the body rows and the quaternion columns, bound to the one-kernel
    f ``rhs``'s buffers and to ``pattern``'s buffer, valid while ``rhs`` and the discrete state
    ``key`` are the ones it was made in; ``row_scale`` the final gather's."""

    def __init__(self, rhs: Any, key: bytes, pattern: Pattern, chain: Any, row_scale: np.ndarray) -> None:
        self.rhs, self.key, self.pattern, self.chain, self.row_scale = rhs, key, pattern, chain, row_scale


class NativeJacobian:
    """A chain's Jacobian as C steps for a compiled step loop (``model.compiled.esdirk``), so
    that a Jacobian refresh calls no Python: ``assemble[k]`` runs the plan's kernels and the
    CSR gather into ``data[k]``, the values of ``matrices[k]`` (made once, sharing the
    pattern's structure). Two buffers, so that the one the solver holds is never written
    while it holds it (``OdeProblem.jac``: a matrix handed over stays as it is). ``holds``: the
    kernel f's ``native_holds`` (the steps read its buffers: the loop makes the f there first
    where they do not hold the state, as :meth:`Jacobian.__call__` does). Valid while ``plan``
    is the Jacobian's chain (``Jacobian.current_chain``). Each solver makes its own (the buffers
are the solver's: two solvers on one System do not write each other's matrices)."""

    def __init__(self, plan: StepChainPlan) -> None:
        pat = plan.pattern
        indices, indptr, src = pat.csr[:3]
        self.plan, self.rhs = plan, plan.rhs
        self.data = (np.zeros(len(src)), np.zeros(len(src)))
        self.matrices = tuple(csr_from_structure(pat.csr, d) for d in self.data)
        self.assemble = tuple(compiled.assembly.StepChain(
            list(plan.chain.steps) + [compiled.assembly.RowGather(pat.work, plan.row_scale, indptr, src, d)])
            for d in self.data)
        self.holds = plan.rhs.native_holds()

    @property
    def runs(self) -> int:
        """Jacobians made by ``assemble``."""
        return sum(a.runs for a in self.assemble)

# A kernel bound to its arrays once (checked then), so that it can be run again and again from
# their present values: by Python (``run``) or, without a Python frame, as a step of
# ``model.compiled.assembly.StepChain`` (``native``: a capsule of native.pxi's step). Each
# module that has such kernels includes this file (the modules are vendored under other names
# and do not cimport each other): its kernels subclass its BoundKernel.

cdef class BoundKernel:
    """Base of the bound kernels: ``run_c`` recomputes the outputs from the bound arrays."""

    def run(self) -> None:
        """The outputs from the bound arrays' present values."""
        self.run_c()

    def native(self) -> tuple:
        """(capsule of ``native.pxi``'s step, self): ``run`` for a compiled step chain."""
        return PyCapsule_New(<void*>bound_kernel_step, NATIVE_STEP, NULL), self

    cdef void run_c(self) noexcept:
        pass


cdef void bound_kernel_step(void* obj) noexcept:
    """``native_step_t`` of every BoundKernel (its own ``run_c``, by the class's vtable)."""
    (<BoundKernel>obj).run_c()

# C-level entry points that the compiled step loop (esdirk.pyx) calls without Python frames: a
# kernel hands out (capsule of one of these functions, itself); the loop keeps the object alive
# while it holds the pointer. Called with the GIL held (the step loop calls Python between them).

from cpython.pycapsule cimport PyCapsule_New, PyCapsule_GetPointer

# f(obj, t [s], x (n,), dx (n,) out): a LineRhs's f
ctypedef void (*native_f_t)(void* obj, double t, const double* x, double* dx) noexcept
# solve(obj, rhs (n,), out (n,)): (I - a J)^-1 rhs with the kernel's last factorization
ctypedef void (*native_solve_t)(void* obj, const double* rhs, double* out) noexcept

cdef const char* NATIVE_F = b"aquasim.native_f"
cdef const char* NATIVE_SOLVE = b"aquasim.native_solve"

# step(obj): a bound kernel's computation from its arrays' present values (a Jacobian's blocks:
# ``model.compiled.assembly.StepChain`` runs a list of them); checked when bound, cannot fail
ctypedef void (*native_step_t)(void* obj) noexcept
cdef const char* NATIVE_STEP = b"aquasim.native_step"

# holds(obj, t [s], x (n,)): 1 if a LineRhs's buffers hold its latest evaluation, made at exactly
# (t, x) (``LineRhs.holds``), else 0
ctypedef int (*native_holds_t)(void* obj, double t, const double* x) noexcept
cdef const char* NATIVE_HOLDS = b"aquasim.native_holds"

# factor(obj, a [s], bad out): I - a J factored from the values the kernel's buffer holds; 0, or
# the kernel's ``factor`` code (``bad``: its detail, as the Python ``factor`` returns them)
ctypedef int (*native_factor_t)(void* obj, double a, long* bad) noexcept
cdef const char* NATIVE_FACTOR = b"aquasim.native_factor"

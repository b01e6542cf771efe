# Array arguments of the f-path kernels, checked and read through numpy's C API (included by
# the kernel modules: no cross-module cimport, see model/compiled/__init__.py).
#
# Why not typed memoryviews: each memoryview argument of a call costs ~0.5 us (buffer request,
# format parsing, a memoryview object), more than the short loops of a longline's groups; the
# checks here (type, dtype, dimensions, C order, writeable) cost ~20 ns. The checks are the
# ones a memoryview argument makes, plus the row count where the caller knows it.

cimport numpy as cnp

cnp.import_array()

ctypedef cnp.int64_t index_t


cdef inline cnp.ndarray checked(object a, int typenum, Py_ssize_t n, Py_ssize_t w, bint write,
                                str name, Py_ssize_t w2=0):
    """``a`` as an ndarray of type ``typenum`` (NPY_UINT8 takes NPY_BOOL too), C-contiguous,
    shape (n,) for w == 0, (n, w) for w > 0, (n, w, w2) for w2 > 0 too (n < 0: any row
    count), writeable if ``write``; else ValueError naming it."""
    cdef cnp.ndarray arr
    cdef int tn
    if not cnp.PyArray_Check(a):
        raise ValueError(f"{name}: a numpy array, got {type(a).__name__}")
    arr = <cnp.ndarray>a
    tn = cnp.PyArray_TYPE(arr)
    if tn == cnp.NPY_BOOL and typenum == cnp.NPY_UINT8:
        tn = typenum
    if tn != typenum or not cnp.PyArray_IS_C_CONTIGUOUS(arr) \
            or cnp.PyArray_NDIM(arr) != (3 if w2 > 0 else 2 if w > 0 else 1) \
            or (n >= 0 and cnp.PyArray_DIM(arr, 0) != n) or (w > 0 and cnp.PyArray_DIM(arr, 1) != w) \
            or (w2 > 0 and cnp.PyArray_DIM(arr, 2) != w2):
        want = {cnp.NPY_DOUBLE: "float64", cnp.NPY_INT64: "int64", cnp.NPY_UINT8: "uint8"}[typenum]
        raise ValueError(f"{name}: a C-contiguous {want} array of shape "
                         f"({'M' if n < 0 else n}{', ' + str(w) if w > 0 else ','}{', ' + str(w2) if w2 > 0 else ''}), got "
                         f"{a.dtype} {a.shape}{'' if cnp.PyArray_IS_C_CONTIGUOUS(arr) else ' strided'}")
    if write and not cnp.PyArray_ISWRITEABLE(arr):
        raise ValueError(f"{name}: a writeable array")
    return arr


cdef inline const double* rd(object a, Py_ssize_t n, Py_ssize_t w, str name) except? NULL:
    """Data of a float64 input (see ``checked``)."""
    return <const double*>cnp.PyArray_DATA(checked(a, cnp.NPY_DOUBLE, n, w, False, name))


cdef inline double* wr(object a, Py_ssize_t n, Py_ssize_t w, str name) except? NULL:
    """Data of a float64 output (see ``checked``)."""
    return <double*>cnp.PyArray_DATA(checked(a, cnp.NPY_DOUBLE, n, w, True, name))


cdef inline const double* rd3(object a, Py_ssize_t n, str name) except? NULL:
    """Data of a float64 (n, 3, 3) input (rotation matrices)."""
    return <const double*>cnp.PyArray_DATA(checked(a, cnp.NPY_DOUBLE, n, 3, False, name, 3))


cdef inline double* wr3(object a, Py_ssize_t n, str name) except? NULL:
    """Data of a float64 (n, 3, 3) output."""
    return <double*>cnp.PyArray_DATA(checked(a, cnp.NPY_DOUBLE, n, 3, True, name, 3))


cdef inline Py_ssize_t none_or(object a, Py_ssize_t n, str name) except -1:
    """Rows of an optional input: 0 (empty: "none", e.g. no waves) or n, else ValueError."""
    cdef Py_ssize_t m = nrows(a)
    if m != 0 and m != n:
        raise ValueError(f"{name}: {n} rows or empty, got {m}")
    return m


cdef inline const index_t* ri(object a, Py_ssize_t n, str name) except? NULL:
    """Data of an int64 (n,) input."""
    return <const index_t*>cnp.PyArray_DATA(checked(a, cnp.NPY_INT64, n, 0, False, name))


cdef inline const unsigned char* ru8(object a, Py_ssize_t n, str name) except? NULL:
    """Data of a uint8 or bool (n,) input."""
    return <const unsigned char*>cnp.PyArray_DATA(checked(a, cnp.NPY_UINT8, n, 0, False, name))


cdef inline unsigned char* wu8(object a, Py_ssize_t n, str name) except? NULL:
    """Data of a uint8 or bool (n,) output."""
    return <unsigned char*>cnp.PyArray_DATA(checked(a, cnp.NPY_UINT8, n, 0, True, name))


cdef inline Py_ssize_t nrows(object a) except -1:
    """Length of the first axis of an ndarray (its row count)."""
    if not cnp.PyArray_Check(a):
        raise ValueError(f"a numpy array, got {type(a).__name__}")
    return cnp.PyArray_DIM(<cnp.ndarray>a, 0) if cnp.PyArray_NDIM(<cnp.ndarray>a) > 0 else 1


cdef inline cnp.ndarray empty_rows(Py_ssize_t n, Py_ssize_t w):
    """A new float64 array (n, w), or (n,) for w == 0 (cheaper than ``np.empty`` from Python)."""
    cdef cnp.npy_intp dims[2]
    dims[0], dims[1] = n, w
    return cnp.PyArray_EMPTY(2 if w > 0 else 1, dims, cnp.NPY_DOUBLE, 0)

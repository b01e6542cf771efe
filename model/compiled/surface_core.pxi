# The free surface's submerged fractions (``model.components.free_surface``: sphere_fraction,
# bar_fraction, ramp_fraction, the numpy reference), included once by each module that needs
# them (nodes.pyx, bodies.pyx, explicit.pyx) before nodes_core.pxi / bodies_core.pxi.


cdef inline double wet_fraction(long shape, double s, double size, double* dphi) noexcept nogil:
    """phi of a body whose centre is s [m] below the surface, dphi/ds [1/m] into dphi: shape 0
    a line's smoothstep over its diameter ``size``, 1 a sphere's cap of radius ``size``, 2 a
    bar's linear fraction over its vertical extent ``size``."""
    cdef double w, h, r3
    if shape == 1:                  # sphere: h = clip(r + s, 0, 2r)
        h = size + s
        if h < 0.0:
            h = 0.0
        elif h > 2.0 * size:
            h = 2.0 * size
        r3 = 4.0 * (size * size * size)
        dphi[0] = 3.0 * h * (2.0 * size - h) / r3
        return h * h * (3.0 * size - h) / r3
    w = s / size + 0.5
    if shape == 2:                  # bar: linear over its extent
        dphi[0] = 1.0 / size if w > 0.0 and w < 1.0 else 0.0
        return 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)
    if w < 0.0:                     # line: smoothstep over its diameter
        w = 0.0
    elif w > 1.0:
        w = 1.0
    dphi[0] = 6.0 * w * (1.0 - w) / size
    return w * w * (3.0 - 2.0 * w)

"""Thin-film optics: the exact Airy sum the renderer uses, vectorised over numpy arrays."""

import numpy as _np

from . import _native


def reflectance(thickness_nm, angle_deg, wavelength_nm, ior=1.33):
    """Unpolarised reflectance (the mean of s and p) of a soap film in air.

    `thickness_nm`, `angle_deg` (of incidence, from the normal) and `wavelength_nm` are
    numbers or arrays broadcast against each other; returns a float64 array of their
    broadcast shape (a 0-d array for three numbers). `ior` is the film's refractive
    index. Checked against the transfer-matrix package tmm.
    """
    t, a, w = _np.broadcast_arrays(
        _np.asarray(thickness_nm, dtype=_np.float64),
        _np.asarray(angle_deg, dtype=_np.float64),
        _np.asarray(wavelength_nm, dtype=_np.float64),
    )
    shape = t.shape
    flat = [_np.ascontiguousarray(x).reshape(-1) for x in (t, a, w)]
    return _native.reflectance_flat(flat[0], flat[1], flat[2], float(ior)).reshape(shape)

"""What geosph needs to run on PySPH's OpenCL/CUDA backends.

Two things:

1. :func:`push_initial_state` (called by
   :meth:`geosph.scheme.GeoScheme.setup_properties`, i.e. once the scene
   has made its particles).  On a GPU backend a particle array copies its
   properties to the device when it is made and when a property is added;
   values set on the host afterwards (the initial stress, a wall's
   friction, normals and part codes) stay on the host, and the first pull
   from the device (PySPH's neighbour search does one) overwrites them with
   zeros.  All properties are pushed again.
2. :func:`enable_gpu_workarounds` (called by
   :class:`geosph.scheme.SymplecticEuler` when it is handed a GPU neighbour
   search).  PySPH 1.0b2's GPU neighbour search (``ZOrderGPUNNPS.set_context``) casts a
one-element device array fetched with ``Array.get()`` to an integer.  NumPy
2 refuses that conversion ("only 0-dimensional arrays can be converted to
Python scalars"), so ``--opencl`` stops in the first step.  The fix here is
local: one-element arrays fetched from a device come back as a
:class:`_OneElement` array, which behaves as the ordinary one-element
array in every way and also converts to ``int`` / ``float`` as NumPy 1 did.
Nothing changes on the Cython backend or for arrays of other sizes.
"""
import numpy as np

__all__ = ["enable_gpu_workarounds", "push_initial_state"]


def push_initial_state(arrays):
    """Copy every property of ``arrays`` from the host to the device."""
    for pa in arrays:
        if getattr(pa, "gpu", None) is not None:
            pa.gpu.push()


class _OneElement(np.ndarray):
    """A one-element array that still converts to a Python scalar."""

    def __int__(self):
        return int(self.reshape(-1)[0])

    def __index__(self):
        return int(self.reshape(-1)[0])

    def __float__(self):
        return float(self.reshape(-1)[0])


_done = False


def enable_gpu_workarounds():
    """Install the workaround once (idempotent; call when a GPU backend
    is in use)."""
    global _done
    if _done:
        return
    from compyle.array import Array
    original = Array.get

    def get(self):
        out = original(self)
        if (self.backend != "cython" and isinstance(out, np.ndarray) and
                out.size == 1 and out.ndim == 1):
            return out.view(_OneElement)
        return out

    get.__doc__ = original.__doc__
    Array.get = get
    _done = True

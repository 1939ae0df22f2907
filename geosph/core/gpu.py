"""What geosph needs to run on PySPH's OpenCL/CUDA backends.

Three things:

1. :func:`push_initial_state` (called by
   :meth:`geosph.core.scheme.GeoScheme.setup_properties`, i.e. once the scene
   has made its particles).  On a GPU backend a particle array copies its
   properties to the device when it is made and when a property is added;
   values set on the host afterwards (the initial stress, a wall's
   friction, normals and part codes) stay on the host, and the first pull
   from the device (PySPH's neighbour search does one) overwrites them with
   zeros.  All properties are pushed again, with the number of real
   particles (zero for an array read from a file).
2. :func:`enable_gpu_workarounds` (called by
   :class:`geosph.core.scheme.SymplecticEuler` when it is handed a GPU neighbour
   search).  PySPH 1.0b2's GPU neighbour search
   (``ZOrderGPUNNPS.set_context``) casts a one-element device array
   fetched with ``Array.get()`` to an integer.  NumPy 2 refuses that
   conversion ("only 0-dimensional arrays can be converted to Python
   scalars"), so ``--opencl`` stops in the first step.  The fix here is
   local: one-element arrays fetched from a device come back as a
   :class:`_OneElement` array, which behaves as the ordinary one-element
   array in every way and also converts to ``int`` / ``float`` as NumPy 1
   did.  Nothing changes on the Cython backend or for arrays of other
   sizes.
3. The per-step callbacks that read particle values (the run guard, the
   snapshot of the last good state, the settling criterion) must see the
   device's values: PySPH refreshes the host copy only when it writes
   output.  :func:`on_device` tells them where the values live, and
   :func:`device_reduction` gives them a reduction that runs on the device
   (one small kernel, one number back), so nothing the size of the
   particle arrays crosses the bus at every step.
"""
import numpy as np

__all__ = ["enable_gpu_workarounds", "push_initial_state", "on_device",
           "device_reduction"]


def on_device(pa):
    """True when the particle array ``pa`` lives on a GPU backend's device
    (its host copy is then current only right after an output)."""
    return getattr(pa, "gpu", None) is not None


def push_initial_state(arrays):
    """Copy every property of ``arrays`` from the host to the device, and
    set the number of real particles on both.  An array read from a file
    (a saved geostatic state, the output a ``--resume`` continues from) has
    its device copy made while it is still empty: the device counts no
    real particle, the loops would skip them all, and PySPH's first pull
    hands that count to the host, whose property views then show no
    particle.  The real ones (tag 0) come first."""
    for pa in arrays:
        if on_device(pa):
            tag = pa.properties["tag"].get_npy_array()
            n = int(np.count_nonzero(tag == 0))
            pa.set_num_real_particles(n)
            pa.gpu.num_real_particles = n
            pa.gpu.push()


_reductions = {}


def device_reduction(map_func, reduce_expr, backend):
    """A compyle ``Reduction`` of ``map_func(i, ...)`` by ``reduce_expr``
    (for example ``"a + b"``) on ``backend``, made (and compiled) once per
    function and backend; call it with the device arrays and scalars that
    ``map_func`` takes after ``i``."""
    key = (map_func, reduce_expr, backend)
    red = _reductions.get(key)
    if red is None:
        from compyle.api import Reduction
        red = _reductions[key] = Reduction(reduce_expr, map_func=map_func,
                                           backend=backend)
    return red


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

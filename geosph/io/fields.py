"""Reading an output file's arrays and the stress invariants derived from
them (for export, the viewer and the analyses).

Stress is tension positive; plane strain keeps ``sigma_zz`` (``s22``).
"""
import numpy as np
from pysph.solver.utils import load

__all__ = ["load_arrays", "mean_stress", "von_mises_q"]


def load_arrays(fname):
    """``{name: ParticleArray}`` of an output file."""
    return load(fname)["arrays"]


def mean_stress(pa):
    """``p = tr(sigma)/3`` (tension positive) including ``sigma_zz``."""
    return (pa.s00 + pa.s11 + pa.s22) / 3.0


def von_mises_q(pa):
    """``q = sqrt(3/2 s:s)`` of the plane-strain stress."""
    p = mean_stress(pa)
    ss = ((pa.s00 - p) ** 2 + (pa.s11 - p) ** 2 + (pa.s22 - p) ** 2 +
          2.0 * pa.s01 ** 2)
    return np.sqrt(1.5 * ss)

"""Listing and checking the output files of a run.

PySPH names its output files ``<fname>_<count>.hdf5`` (``.npz``); a run
resumed on another number of ranks may write one step twice.  Everything
that reads a run folder (analyses, export, resume checks) lists its files
here.
"""
import glob
import os

from geosph.core.errors import UserError

__all__ = ["output_count", "one_per_step", "other_scene", "latest_output",
           "output_file"]


def output_count(path):
    """The step number in a PySPH output name ``<fname>_<count>.<ext>``,
    or ``None`` for another file (``settled_state.hdf5``)."""
    stem = os.path.splitext(os.path.basename(path))[0]
    tail = stem.rsplit("_", 1)[-1]
    return int(tail) if tail.isdigit() else None


def one_per_step(files):
    """``files`` (output files in step order) with one file per step: a
    run resumed on another number of ranks writes the step it resumes
    from again under the new name (``NAME_0_02150`` then ``NAME_02150``),
    which an analysis would count twice; the one written last is kept."""
    by_step = {}
    for f in files:
        n = output_count(f)
        old = by_step.get(n)
        if old is None or os.path.getmtime(f) >= os.path.getmtime(old):
            by_step[n] = f
    return [by_step[n] for n in sorted(by_step, key=lambda n: (n is None,
                                                               n or 0))]


def other_scene(directory, fname):
    """The scene whose run a folder holds when it is not ``fname`` (the
    first other ``NAME.info`` there), or ``None``."""
    others = sorted(os.path.splitext(f)[0] for f in os.listdir(directory)
                    if f.endswith(".info") and f != fname + ".info")
    return others[0] if others else None


def latest_output(directory, fname):
    """The output file of ``fname`` with the highest step in
    ``directory``, or ``None``."""
    files = [f for f in glob.glob(os.path.join(directory, fname + "_*"))
             if f.endswith((".hdf5", ".npz")) and output_count(f) is not None]
    if not files:
        return None
    return max(files, key=output_count)


def output_file(name, path):
    """``path`` is a PySPH output file that can be read (``--restart-file``,
    ``--init-from``, a file to export); returns its absolute path."""
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise UserError("%s %s does not exist" % (name, path))
    if not path.endswith((".hdf5", ".npz")):
        raise UserError("%s %s is not a PySPH output file (.hdf5 or .npz)"
                        % (name, path))
    from pysph.solver.utils import load
    try:
        data = load(path)
        ok = "arrays" in data and "solver_data" in data
    except Exception as e:      # h5py, numpy and PySPH's own errors
        raise UserError("%s %s cannot be read (%s: %s); it may be cut off "
                        "or not a PySPH output file"
                        % (name, path, type(e).__name__, e))
    if not ok:
        raise UserError("%s %s holds no particle arrays" % (name, path))
    return path

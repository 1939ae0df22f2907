"""Export geosph output files for ParaView (``geosph export DIR``).

Two formats, both opened by ParaView's own readers (File > Open):

``vtk``
    VTK XML unstructured grids, one ``ARRAY_NNNNN.vtu`` per particle array
    and output file (particles are vertex cells), and one ``ARRAY.pvd``
    per particle array listing them with their times, so ParaView plays
    the run as a time series.  Written here as plain ASCII XML (no VTK
    library needed).
``xdmf``
    one HDF5 file per output file (``NAME_NNNNN.h5``, a group per particle
    array) and one ``NAME.xdmf`` (XDMF 2, read by ParaView's "XDMF Reader")
    describing the whole time series; needs ``h5py``, which geosph already
    requires.

Each particle array carries every quantity the output file stores, plus

* ``stress``: the full 3 x 3 Cauchy stress (``sigma_zz`` from plane
  strain), a tensor whose components are named ``xx, xy, xz, yx, yy, yz,
  zx, zy, zz`` (ParaView shows them by those names);
* ``sigma_xx, sigma_yy, sigma_zz, sigma_xy``: the same as scalars;
* ``p = tr(sigma)/3`` (tension positive; negative in
  compression) and ``pressure = -p``, the quantity the paper's pressure
  plots show;
* ``q = sqrt(3/2 s:s)`` (von Mises equivalent stress);
* ``displacement`` (vector ``ux, uy, 0``) and ``displacement_magnitude``
  where the array has a displacement, and ``velocity`` (``u, v, 0``).

Among the stored quantities, ``material`` is each particle's material:
its index in the run's materials, for a layered soil its layer counted
from the top (0 first), so ParaView can colour or threshold the layers.

The derived fields are computed by :func:`derived_fields`, which the
viewer configuration (:mod:`geosph.io.viewer`) uses as well.

Units are SI (:data:`UNITS`; masses per metre of out-of-plane thickness,
the runs being plane strain).  The XDMF files say so for every field (an
``Information Name="units"`` element, and a ``units`` attribute on each
HDF5 dataset); a ``.vtu`` file, whose format has no place for units,
lists them in a comment at its top.

Why one long module: the VTK and XDMF writers share the field names,
units and the manifest of what was exported; each writer is short.
"""
import json
import os
import re
from types import SimpleNamespace
from xml.sax.saxutils import quoteattr

import numpy as np
from pysph.solver.utils import get_files, load

from geosph.io.fields import mean_stress, von_mises_q
from geosph.io.files import one_per_step

__all__ = ["point_data", "derived_fields", "export", "export_vtk",
           "export_xdmf", "write_vtu", "remove_export", "output_files",
           "run_name", "FORMATS", "TENSOR_COMPONENTS", "UNITS"]

FORMATS = ("vtk", "xdmf")
#: component names of the stress tensor, row by row
TENSOR_COMPONENTS = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")
#: stored stress components under their physical names
STRESS_NAMES = {"s00": "sigma_xx", "s11": "sigma_yy", "s22": "sigma_zz",
                "s01": "sigma_xy"}
#: SI units of the fields an export writes ("1": dimensionless); fields
#: not named here (integer labels such as ``pid``, ``tag``, ``part``,
#: ``material``, and
#: the wall's scratch sums of ``--detailed-output``) have none
UNITS = dict(
    {k: "m" for k in ("x", "y", "z", "h", "ux", "uy", "x0", "y0",
                      "displacement", "displacement_magnitude", "points")},
    **{k: "m/s" for k in ("u", "v", "uw", "vw", "velocity")},
    **{k: "m/s^2" for k in ("au", "av")},
    **{k: "Pa" for k in ("s00", "s01", "s11", "s22", "sigma_xx", "sigma_yy",
                         "sigma_zz", "sigma_xy", "p", "pressure", "q",
                         "stress")},
    **{k: "1/s" for k in ("v00", "v01", "v10", "v11")},
    **{k: "1" for k in ("eps_acc_p", "eps_vol", "mu", "nx", "ny", "bl00",
                        "bl01", "bl10", "bl11")},
    arho="kg/(m^3 s)",
    m="kg/m", rho="kg/m^3")
#: properties every array has that say nothing in a picture
_SKIP = {"x", "y", "z"}


def output_files(path):
    """The PySPH output files of a run folder (by its ``.info`` file, in
    step order), or ``[path]`` for a single file; ``ValueError`` if none."""
    if os.path.isfile(path):
        from geosph.io.files import output_file
        return [output_file("geosph export", path)]
    if not os.path.isdir(path):
        raise ValueError("%s is neither an output folder nor a file" % path)
    files = one_per_step(get_files(path))
    if not files:
        raise ValueError("no PySPH output files in %s" % path)
    return files


def _stored(pa):
    """Names of the properties the output file really holds."""
    names = list(pa.output_property_arrays) or list(pa.properties)
    return [n for n in names if n in pa.properties and pa.stride.get(n, 1)
            == 1]


def derived_fields(pa, select=slice(None)):
    """``p``, ``pressure``, ``q`` (where the array has a stress) and
    ``displacement_magnitude`` (where it has ``ux, uy``) of the particles
    ``select`` of a particle array, as ``{name: array}``."""
    get = lambda n: np.asarray(pa.get(n, only_real_particles=False),
                               dtype=float)[select]
    out = {}
    if all(k in pa.properties for k in STRESS_NAMES):
        s = SimpleNamespace(**{k: get(k) for k in STRESS_NAMES})
        out["p"] = mean_stress(s)          # the analysis reads s.s00, ...
        out["pressure"] = -out["p"]
        out["q"] = von_mises_q(s)
    if "ux" in pa.properties and "uy" in pa.properties:
        out["displacement_magnitude"] = np.hypot(get("ux"), get("uy"))
    return out


def point_data(pa):
    """Points and fields of a particle array (real particles only).

    Returns ``(points, scalars, vectors, tensors)``: ``points`` is ``(n, 3)``;
    ``scalars`` maps a name to an ``(n,)`` array, ``vectors`` to ``(n, 3)``
    and ``tensors`` to ``(n, 9)`` (row-major, see
    :data:`TENSOR_COMPONENTS`).
    """
    real = pa.tag == 0 if "tag" in pa.properties else slice(None)
    get = lambda n: np.asarray(pa.get(n, only_real_particles=False),
                               dtype=float)[real]
    x, y = get("x"), get("y")
    z = get("z") if "z" in pa.properties else np.zeros_like(x)
    points = np.column_stack([x, y, z])
    scalars = {}
    for name in _stored(pa):
        if name not in _SKIP:
            scalars[name] = get(name)
    vectors = {"velocity": np.column_stack(
        [get("u"), get("v"), np.zeros_like(x)])}
    tensors = {}
    if all(k in pa.properties for k in STRESS_NAMES):
        s = {k: get(k) for k in STRESS_NAMES}
        for k, name in STRESS_NAMES.items():
            scalars[name] = s[k]
        zero = np.zeros_like(x)
        tensors["stress"] = np.column_stack(
            [s["s00"], s["s01"], zero, s["s01"], s["s11"], zero,
             zero, zero, s["s22"]])
    scalars.update(derived_fields(pa, real))
    if "displacement_magnitude" in scalars:
        vectors["displacement"] = np.column_stack(
            [get("ux"), get("uy"), np.zeros_like(x)])
    return points, scalars, vectors, tensors


def _arrays(fname):
    data = load(fname)
    return float(data["solver_data"].get("t", 0.0)), data["arrays"]


def _stem(fname):
    return os.path.splitext(os.path.basename(fname))[0]


def run_name(files):
    """The run's name (PySPH's ``fname``) from its output files: the
    stem without the step, and without the rank that a parallel run's
    files carry (``NAME_0_00150``) where the folder's ``NAME.info`` says
    so."""
    name = _stem(files[0]).rsplit("_", 1)[0]
    m = re.match(r"(.+)_\d+$", name)
    if m and os.path.exists(os.path.join(os.path.dirname(files[0]),
                                         m.group(1) + ".info")):
        return m.group(1)
    return name


#: the list, kept in each export folder, of the files each run's export
#: wrote there (by source folder): a new export, or ``--overwrite`` of the
#: run, removes those and only those
MANIFEST = ".geosph_export.json"


def _manifest(outdir):
    """``{source folder: [file names]}`` of ``outdir``'s manifest; what is
    not of that form (a damaged or foreign file) counts as nothing."""
    path = os.path.join(outdir, MANIFEST)
    try:
        with open(path) as f:
            m = json.load(f)
    except (OSError, ValueError):
        return {}
    if not isinstance(m, dict):
        return {}
    return {k: [n for n in v if isinstance(n, str)] for k, v in m.items()
            if isinstance(k, str) and isinstance(v, list)}


def _write_manifest(outdir, manifest):
    path = os.path.join(outdir, MANIFEST)
    if manifest:
        with open(path, "w") as f:
            json.dump(manifest, f, indent=1)
    elif os.path.exists(path):
        os.remove(path)


def remove_export(outdir, source):
    """Remove the files an earlier export of the run in folder ``source``
    wrote into ``outdir`` (as its manifest lists them; other files stay).
    An export writes only the steps it finds, so an earlier export's
    other steps would join its series.  Returns the number removed."""
    if not os.path.isdir(outdir):
        return 0
    manifest = _manifest(outdir)
    gone = 0
    for name in manifest.pop(os.path.realpath(source), []):
        f = os.path.join(outdir, os.path.basename(name))
        if os.path.isfile(f):
            os.remove(f)
            gone += 1
    _write_manifest(outdir, manifest)
    return gone


def _record_export(outdir, source, names):
    """List ``names`` as written by the export of ``source``; a file of
    the same name another run's export wrote there is overwritten, so it
    leaves that run's list."""
    manifest = _manifest(outdir)
    names = set(names)
    for k in list(manifest):
        manifest[k] = [n for n in manifest[k] if n not in names]
        if not manifest[k]:
            del manifest[k]
    manifest[os.path.realpath(source)] = sorted(names)
    _write_manifest(outdir, manifest)


def _source(files):
    return os.path.dirname(os.path.realpath(files[0])) if files else ""


# -- VTK XML -----------------------------------------------------------------
def _data_array(name, values, components=None):
    values = np.asarray(values, dtype=float)
    ncomp = 1 if values.ndim == 1 else values.shape[1]
    attrs = 'type="Float64" Name=%s format="ascii"' % quoteattr(name)
    if ncomp > 1:
        attrs += ' NumberOfComponents="%d"' % ncomp
        for i, c in enumerate(components or ()):
            attrs += ' ComponentName%d=%s' % (i, quoteattr(c))
    body = " ".join("%.17g" % v for v in values.ravel())
    return '        <DataArray %s>\n          %s\n        </DataArray>\n' % (
        attrs, body)


def write_vtu(path, points, scalars, vectors, tensors):
    """One VTK XML unstructured grid of vertex cells (ASCII)."""
    n = len(points)
    units = ["%s [%s]" % (k, UNITS[k]) for k in
             list(scalars) + list(vectors) + list(tensors) if k in UNITS]
    out = ['<?xml version="1.0"?>\n',
           '<!-- geosph export; SI units: points [m], %s -->\n'
           % ", ".join(units),
           '<VTKFile type="UnstructuredGrid" version="1.0" '
           'byte_order="LittleEndian" header_type="UInt64">\n',
           '  <UnstructuredGrid>\n',
           '    <Piece NumberOfPoints="%d" NumberOfCells="%d">\n' % (n, n)]
    first = "pressure" if "pressure" in scalars else next(iter(scalars),
                                                          None)
    out.append('      <PointData%s%s%s>\n' % (
        ' Scalars=%s' % quoteattr(first) if first else "",
        ' Vectors="velocity"' if "velocity" in vectors else "",
        ' Tensors="stress"' if "stress" in tensors else ""))
    for name, v in scalars.items():
        out.append(_data_array(name, v))
    for name, v in vectors.items():
        out.append(_data_array(name, v, ("x", "y", "z")))
    for name, v in tensors.items():
        out.append(_data_array(name, v, TENSOR_COMPONENTS))
    out.append('      </PointData>\n      <Points>\n')
    out.append(_data_array("Points", points))
    out.append('      </Points>\n      <Cells>\n')
    ints = lambda name, a: (
        '        <DataArray type="Int64" Name="%s" format="ascii">\n'
        '          %s\n        </DataArray>\n'
        % (name, " ".join(str(int(i)) for i in a)))
    out.append(ints("connectivity", np.arange(n)))
    out.append(ints("offsets", np.arange(1, n + 1)))
    out.append(ints("types", np.ones(n, dtype=int)).replace(
        'type="Int64"', 'type="UInt8"'))       # 1 = VTK_VERTEX
    out.append('      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n'
               '</VTKFile>\n')
    with open(path, "w") as f:
        f.writelines(out)
    return path


def export_vtk(files, outdir):
    """Write ``.vtu`` files and one ``.pvd`` series per particle array.
    Returns the ``.pvd`` paths."""
    os.makedirs(outdir, exist_ok=True)
    remove_export(outdir, _source(files))
    series, written = {}, []
    try:
        for fname in files:
            t, arrays = _arrays(fname)
            step = _stem(fname).rsplit("_", 1)[-1]
            for name, pa in arrays.items():
                vtu = "%s_%s.vtu" % (name, step)
                written.append(vtu)
                write_vtu(os.path.join(outdir, vtu), *point_data(pa))
                series.setdefault(name, []).append((t, vtu))
        written += [name + ".pvd" for name in series]
    finally:
        # what was written is listed, even when a file could not be read
        _record_export(outdir, _source(files), written)
    paths = []
    for name, items in series.items():
        path = os.path.join(outdir, name + ".pvd")
        with open(path, "w") as f:
            f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" '
                    'version="0.1">\n  <Collection>\n')
            for t, vtu in items:
                f.write('    <DataSet timestep="%.17g" part="0" file=%s/>\n'
                        % (t, quoteattr(vtu)))
            f.write('  </Collection>\n</VTKFile>\n')
        paths.append(path)
    return paths


# -- XDMF + HDF5 ---------------------------------------------------------------
def _xdmf_item(h5, group, name, shape):
    dims = " ".join(str(d) for d in shape)
    return ('<DataItem Format="HDF" NumberType="Float" Precision="8" '
            'Dimensions="%s">%s:/%s/%s</DataItem>' % (dims, h5, group, name))


def export_xdmf(files, outdir, name=None):
    """Write one HDF5 file per output file and one ``.xdmf`` time series
    describing them; returns the ``.xdmf`` path."""
    import h5py
    os.makedirs(outdir, exist_ok=True)
    name = name or run_name(files)
    remove_export(outdir, _source(files))
    _record_export(outdir, _source(files),
                   [_stem(f) + ".h5" for f in files] + [name + ".xdmf"])
    steps = []
    for fname in files:
        t, arrays = _arrays(fname)
        h5 = _stem(fname) + ".h5"
        grids = []
        with h5py.File(os.path.join(outdir, h5), "w") as f:
            f.attrs["time"] = t
            f.attrs["source"] = os.path.abspath(fname)
            for pname, pa in arrays.items():
                points, scalars, vectors, tensors = point_data(pa)
                g = f.create_group(pname)
                g.create_dataset("points", data=points).attrs["units"] = "m"
                attrs = []
                for kind, fields in (("Scalar", scalars),
                                     ("Vector", vectors),
                                     ("Tensor", tensors)):
                    for k, v in fields.items():
                        d = g.create_dataset(k, data=v)
                        info = ""
                        if k in UNITS:
                            d.attrs["units"] = UNITS[k]
                            info = ('          <Information Name="units" '
                                    'Value=%s/>\n' % quoteattr(UNITS[k]))
                        attrs.append(
                            '        <Attribute Name=%s AttributeType="%s" '
                            'Center="Node">\n%s          %s\n'
                            '        </Attribute>\n'
                            % (quoteattr(k), kind, info,
                               _xdmf_item(h5, pname, k, v.shape)))
                n = len(points)
                grids.append(
                    '      <Grid Name=%s GridType="Uniform">\n'
                    '        <Topology TopologyType="Polyvertex" '
                    'NumberOfElements="%d" NodesPerElement="1"/>\n'
                    '        <Geometry GeometryType="XYZ">\n          %s\n'
                    '        </Geometry>\n%s      </Grid>\n'
                    % (quoteattr(pname), n,
                       _xdmf_item(h5, pname, "points", points.shape),
                       "".join(attrs)))
        steps.append('    <Grid Name="step" GridType="Collection" '
                     'CollectionType="Spatial">\n      <Time Value="%.17g"/>'
                     '\n%s    </Grid>\n' % (t, "".join(grids)))
    path = os.path.join(outdir, name + ".xdmf")
    with open(path, "w") as f:
        f.write('<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" '
                '[]>\n<Xdmf Version="2.0">\n <Domain>\n'
                '  <Grid Name="run" GridType="Collection" '
                'CollectionType="Temporal">\n%s  </Grid>\n </Domain>\n'
                '</Xdmf>\n' % "".join(steps))
    return path


def export(path, fmt="vtk", outdir=None):
    """Export the output files of a run folder (or one file) at ``path``
    in ``fmt`` (``"vtk"`` or ``"xdmf"``) to ``outdir`` (default
    ``PATH/vtk`` or ``PATH/xdmf``, beside a single file).  Returns the
    files to open in ParaView."""
    if fmt not in FORMATS:
        raise ValueError("--format %s is invalid; valid: %s"
                         % (fmt, " or ".join(FORMATS)))
    files = output_files(path)
    if outdir is None:
        base = path if os.path.isdir(path) else os.path.dirname(
            os.path.abspath(path))
        outdir = os.path.join(base, fmt)
    if fmt == "vtk":
        return export_vtk(files, outdir)
    return [export_xdmf(files, outdir)]

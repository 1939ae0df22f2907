"""``geosph export``: the files load back (XML/h5py; VTK's own readers and
meshio where installed) with the values of the source output files."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from pysph.solver.utils import get_files, load

GEOSPH = [sys.executable, "-m", "geosph.cli"]


def geosph(*args):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(GEOSPH + list(args), capture_output=True,
                          text=True, env=env, timeout=600)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A column 300 steps into settling: stresses and displacements are
    non-zero and differ between particles."""
    out = tmp_path_factory.mktemp("column")
    r = geosph("run", "geostatic_column", "-d", str(out), "-q",
               "--max-steps", "300", "--pfreq", "150")
    assert r.returncode == 0, r.stderr[-2000:]
    return out


def reference(pa):
    """Expected fields from the stored components, computed here from the
    full 3x3 tensor (independent of geosph.analysis)."""
    n = len(pa.x)
    sig = np.zeros((n, 3, 3))
    sig[:, 0, 0], sig[:, 1, 1], sig[:, 2, 2] = pa.s00, pa.s11, pa.s22
    sig[:, 0, 1] = sig[:, 1, 0] = pa.s01
    p = np.trace(sig, axis1=1, axis2=2) / 3.0
    dev = sig - p[:, None, None] * np.eye(3)
    q = np.sqrt(1.5 * np.einsum("nij,nij->n", dev, dev))
    return dict(p=p, pressure=-p, q=q, stress=sig.reshape(n, 9),
                displacement_magnitude=np.hypot(pa.ux, pa.uy),
                sigma_xx=pa.s00, sigma_xy=pa.s01, eps_acc_p=pa.eps_acc_p)


def read_vtu(path):
    """``{name: array}`` of a VTK XML ASCII file, component names too."""
    root = ET.parse(path).getroot()
    piece = root.find("UnstructuredGrid/Piece")
    fields, names = {}, {}
    for da in piece.iter("DataArray"):
        v = np.array(da.text.split(), dtype=float)
        k = int(da.get("NumberOfComponents", 1))
        fields[da.get("Name")] = v.reshape(-1, k) if k > 1 else v
        names[da.get("Name")] = [da.get("ComponentName%d" % i)
                                 for i in range(k)] if k > 1 else None
    assert int(piece.get("NumberOfPoints")) == len(fields["Points"])
    return fields, names


def test_vtk_export_values(run_dir):
    r = geosph("export", str(run_dir), "--format", "vtk")
    assert r.returncode == 0, r.stderr
    files = get_files(str(run_dir))
    assert len(files) == 3                       # steps 0, 150, 300
    pvd = ET.parse(run_dir / "vtk" / "soil.pvd").getroot()
    sets = pvd.findall("Collection/DataSet")
    assert len(sets) == len(files)
    for ds, src in zip(sets, files):
        data = load(src)
        assert float(ds.get("timestep")) == pytest.approx(
            float(data["solver_data"]["t"]), rel=1e-14, abs=1e-300)
        soil = data["arrays"]["soil"]
        f, names = read_vtu(run_dir / "vtk" / ds.get("file"))
        np.testing.assert_allclose(f["Points"][:, 0], soil.x, rtol=1e-15)
        np.testing.assert_allclose(f["Points"][:, 1], soil.y, rtol=1e-15)
        for k, v in reference(soil).items():
            # written with 17 significant digits: round-off only
            np.testing.assert_allclose(f[k], v, rtol=1e-12, atol=1e-9,
                                       err_msg=k)
        assert names["stress"] == ["xx", "xy", "xz", "yx", "yy", "yz",
                                   "zx", "zy", "zz"]
        np.testing.assert_allclose(f["displacement"][:, :2],
                                   np.column_stack([soil.ux, soil.uy]),
                                   rtol=1e-12, atol=1e-15)
    # the last state is loaded: compression (p < 0) that grows with depth
    p = f["p"]
    assert (p < 0).mean() > 0.9 and np.corrcoef(p, f["Points"][:, 1])[0, 1] \
        > 0.9
    assert f["displacement_magnitude"].max() > 1e-4
    wall, _ = read_vtu(run_dir / "vtk" / "wall_00300.vtu")
    assert "displacement_magnitude" not in wall and "part" in wall
    # a .vtu has no place for units: a comment at its top names them
    head = open(run_dir / "vtk" / "soil_00300.vtu").read(3000)
    assert "SI units: points [m]" in head and "pressure [Pa]" in head \
        and "velocity [m/s]" in head


def test_xdmf_of_a_parallel_run_is_named_after_the_run(tmp_path):
    """A 2-rank run's files carry the rank (NAME_0_00150): the series is
    NAME.xdmf, as the folder's NAME.info says, not NAME_0.xdmf; without
    an info file naming it a trailing number is part of the name."""
    from geosph.io.export import run_name
    (tmp_path / "retaining_wall.info").write_text("{}")
    files = [str(tmp_path / ("retaining_wall_0_%05d.hdf5" % i))
             for i in (0, 150)]
    assert run_name(files) == "retaining_wall"
    assert run_name([str(tmp_path / "layer_2_00150.hdf5")]) == "layer_2"
    assert run_name([str(tmp_path / "retaining_wall_00150.hdf5")]) == \
        "retaining_wall"


def test_xdmf_export_values(run_dir):
    r = geosph("export", str(run_dir), "--format", "xdmf", "-o",
               str(run_dir / "px"))
    assert r.returncode == 0, r.stderr
    xdmf = run_dir / "px" / "geostatic_column.xdmf"
    root = ET.parse(xdmf).getroot()
    steps = root.findall("Domain/Grid/Grid")
    files = get_files(str(run_dir))
    assert len(steps) == len(files)
    for step, src in zip(steps, files):
        data = load(src)
        assert float(step.find("Time").get("Value")) == pytest.approx(
            float(data["solver_data"]["t"]), rel=1e-14, abs=1e-300)
        grids = {g.get("Name"): g for g in step.findall("Grid")}
        assert set(grids) == {"soil", "wall"}
        soil = data["arrays"]["soil"]
        got = {}
        for att in grids["soil"].findall("Attribute"):
            item = att.find("DataItem")
            fname, dset = item.text.strip().split(":")
            with h5py.File(xdmf.parent / fname, "r") as h:
                v = h[dset][()]
            dims = tuple(int(d) for d in item.get("Dimensions").split())
            assert v.shape == dims
            got[att.get("Name")] = (att.get("AttributeType"), v)
        assert got["stress"][0] == "Tensor" and got["p"][0] == "Scalar"
        assert got["displacement"][0] == "Vector"
        for k, v in reference(soil).items():
            np.testing.assert_allclose(got[k][1], v, rtol=1e-14, atol=1e-12,
                                       err_msg=k)
        # the units travel with the fields (SI; masses per metre of
        # thickness in plane strain)
        units = {att.get("Name"): att.find("Information").get("Value")
                 for att in grids["soil"].findall("Attribute")
                 if att.find("Information") is not None}
        assert units["stress"] == units["q"] == units["sigma_xx"] == "Pa"
        assert units["displacement"] == "m" and units["velocity"] == "m/s"
        assert units["m"] == "kg/m" and units["rho"] == "kg/m^3"
        assert units["eps_acc_p"] == "1" and "pid" not in units
        fname = grids["soil"].find("Geometry/DataItem").text.split(":")[0]
        with h5py.File(xdmf.parent / fname, "r") as h:
            assert h["soil/points"].attrs["units"] == "m"
            assert h["soil/pressure"].attrs["units"] == "Pa"


def test_vtk_library_reads_both_formats(run_dir):
    """VTK's own readers -- the ones ParaView uses -- read the files."""
    vtk = pytest.importorskip("vtk", reason="VTK python wheels not "
                              "installed (pip install vtk)")
    from vtk.util.numpy_support import vtk_to_numpy
    for fmt in ("vtk", "xdmf"):
        assert geosph("export", str(run_dir), "--format", fmt).returncode \
            == 0
    soil = load(get_files(str(run_dir))[-1])["arrays"]["soil"]
    ref = reference(soil)
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(run_dir / "vtk" / "soil_00300.vtu"))
    r.Update()
    pd = r.GetOutput().GetPointData()
    assert pd.GetTensors().GetName() == "stress"
    np.testing.assert_allclose(vtk_to_numpy(pd.GetArray("q")), ref["q"],
                               rtol=1e-12)
    x = vtk.vtkXdmfReader()
    x.SetFileName(str(run_dir / "xdmf" / "geostatic_column.xdmf"))
    x.UpdateInformation()
    times = x.GetOutputInformation(0).Get(
        vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert len(times) == 3
    x.UpdateTimeStep(times[-1])
    blocks = x.GetOutputDataObject(0)
    soil_block = blocks.GetBlock(0)
    assert soil_block.GetNumberOfPoints() == len(soil.x)
    np.testing.assert_allclose(
        vtk_to_numpy(soil_block.GetPointData().GetArray("p")), ref["p"],
        rtol=1e-12)


def test_meshio_reads_vtu(run_dir):
    meshio = pytest.importorskip("meshio", reason="meshio not installed")
    assert geosph("export", str(run_dir)).returncode == 0
    m = meshio.read(run_dir / "vtk" / "soil_00300.vtu")
    soil = load(get_files(str(run_dir))[-1])["arrays"]["soil"]
    np.testing.assert_allclose(m.point_data["pressure"],
                               -reference(soil)["p"], rtol=1e-12)


@pytest.mark.parametrize("args,needle", [
    (["/no/such/dir"], "is neither an output folder nor a file"),
    (["{empty}"], "no PySPH output files in"),
    (["{run}", "--format", "png"], "invalid choice: 'png'"),
    ([], "the following arguments are required: DIR"),
])
def test_export_bad_input(run_dir, tmp_path, args, needle):
    args = [a.format(empty=tmp_path, run=run_dir) for a in args]
    r = geosph("export", *args)
    assert r.returncode == 2
    assert r.stderr.count("geosph: error:") == 1 and needle in r.stderr
    assert "Traceback" not in r.stderr


def test_a_new_export_replaces_the_earlier_one(run_dir, tmp_path):
    """An export writes the steps it finds; the files an earlier export
    wrote of steps no longer there would join the series a viewer opens
    by file name.  They are removed (the export folder's manifest lists
    what each run's export wrote); files it did not write stay, whatever
    their names (ParaView's own saved series look like an export's);
    --overwrite of the run removes the files its exports wrote too."""
    import shutil
    from geosph.io.export import export
    run = tmp_path / "run"
    # (without the exports the other tests made of run_dir)
    shutil.copytree(run_dir, run, ignore=shutil.ignore_patterns("vtk",
                                                                "xdmf"))
    first = sorted(f for f in os.listdir(run) if f.endswith(".hdf5"))[0]
    mine = ("my_slice_3.vtu", "comparison.pvd", "other_00000.h5", "notes.txt")
    for fmt in ("vtk", "xdmf"):
        export(str(run), fmt)
        for f in mine:
            (run / fmt / f).write_text("mine")
    step = first.rsplit("_", 1)[-1].split(".")[0]
    assert (run / "vtk" / ("soil_%s.vtu" % step)).exists()
    os.remove(run / first)                   # that step is gone
    for fmt in ("vtk", "xdmf"):
        export(str(run), fmt)
    assert not (run / "vtk" / ("soil_%s.vtu" % step)).exists()
    assert not (run / "xdmf" / first.replace(".hdf5", ".h5")).exists()
    r = geosph("run", "geostatic_column", "-d", str(run), "-q",
               "--max-steps", "10", "--overwrite")
    assert r.returncode == 0, r.stderr[-2000:]
    for fmt in ("vtk", "xdmf"):
        assert sorted(os.listdir(run / fmt)) == sorted(mine), fmt


def test_export_manifest_guards_other_files(tmp_path):
    """What the manifest lets an export remove: only its own run's files.
    A file another run's export overwrote leaves that run's list; a
    damaged or foreign manifest counts as empty (nothing is removed)."""
    import json
    from geosph.io.export import MANIFEST, _record_export, remove_export
    out = tmp_path / "out"
    out.mkdir()
    for n in ("soil_00000.vtu", "soil.pvd", "x", "mine.vtu"):
        (out / n).write_text("")
    _record_export(str(out), str(tmp_path / "a"), ["soil_00000.vtu",
                                                   "soil.pvd"])
    # run b's export wrote the same names: they are b's now
    _record_export(str(out), str(tmp_path / "b"), ["soil_00000.vtu",
                                                   "soil.pvd"])
    assert remove_export(str(out), str(tmp_path / "a")) == 0
    assert (out / "soil.pvd").exists()
    assert remove_export(str(out), str(tmp_path / "b")) == 2
    assert sorted(os.listdir(out)) == ["mine.vtu", "x"]
    for damaged in (json.dumps({str(tmp_path / "a"): "x"}), "[]", "null",
                    "{"):
        (out / MANIFEST).write_text(damaged)
        assert remove_export(str(out), str(tmp_path / "a")) == 0
        assert (out / "x").exists() and (out / "mine.vtu").exists()

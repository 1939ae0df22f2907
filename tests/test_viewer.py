"""``pysph view`` on geosph output: the configuration geosph writes, the
derived scalars, and a real viewer under a virtual display (Xvfb) whose
screenshot shows the soil coloured by pressure (skipped, with the reason,
where Mayavi, Qt or Xvfb is missing: ``pip install geosph[viewer]`` and
``apt-get install xvfb``)."""
import json
import os
import shutil
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from pysph.solver.utils import get_files, load

from geosph.io import viewer

GEOSPH = [sys.executable, "-m", "geosph.cli"]
ENV = dict(os.environ, OMP_NUM_THREADS="1")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("column")
    r = subprocess.run(GEOSPH + ["run", "geostatic_column", "-d", str(out),
                                 "-q", "--max-steps", "400", "--pfreq",
                                 "200"], capture_output=True, text=True,
                       env=ENV, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return out


def test_run_writes_viewer_config_and_keeps_an_edited_one(run_dir, tmp_path):
    cfg = (run_dir / "mayavi_config.py").read_text()
    assert cfg == viewer.CONFIG
    compile(cfg, "mayavi_config.py", "exec")
    edited = tmp_path / "mayavi_config.py"
    edited.write_text("# mine\n")
    viewer.write_config(SimpleNamespace(rank=0, output_dir=str(tmp_path)))
    assert edited.read_text() == "# mine\n"
    # other MPI ranks write nothing
    other = tmp_path / "r1"
    other.mkdir()
    assert viewer.write_config(SimpleNamespace(rank=1,
                                               output_dir=str(other))) is None
    assert not (other / "mayavi_config.py").exists()


def test_derived_scalars_the_viewer_adds(run_dir):
    """The viewer's ``_add_NAME`` methods store the right values, also over
    the zero ``p`` every PySPH array carries."""
    soil = load(get_files(str(run_dir))[-1])["arrays"]["soil"]
    assert "p" in soil.properties and not soil.p.any()
    helper = SimpleNamespace(updated=False)
    for name in viewer.DERIVED:
        viewer._adder(name)(helper, soil)
    tr = soil.s00 + soil.s11 + soil.s22
    np.testing.assert_allclose(soil.p, tr / 3.0, rtol=1e-14)
    np.testing.assert_allclose(soil.pressure, -tr / 3.0, rtol=1e-14)
    np.testing.assert_allclose(soil.displacement_magnitude,
                               np.hypot(soil.ux, soil.uy), rtol=1e-14)
    assert "q" in soil.output_property_arrays and helper.updated
    assert (soil.pressure > 0).mean() > 0.9     # soil in compression


SNAP = r'''
# run by `pysph view DIR snap.py` in the viewer's namespace
import json, os
from pyface.timer.api import do_after
from pyface.qt import QtGui
OUT = os.environ["GEOSPH_SNAP_OUT"]

def helpers():
    return {h.name: h for h in particle_arrays.values()}

def wait(tries=[0]):
    soil = helpers().get("soil")
    ready = soil is not None and soil.plot is not None and \
        soil.scalar == "pressure"          # geosph's config has run
    if not ready and tries[0] < 30:
        tries[0] += 1
        do_after(1000, wait)
        return
    viewer.file_count = len(viewer.files) - 1     # the last output
    do_after(2000, shoot)

def shoot():
    scene.save_png(os.path.join(OUT, "scene.png"))
    QtGui.QApplication.primaryScreen().grabWindow(0).save(
        os.path.join(OUT, "screen.png"))
    info = {n: dict(scalar=h.scalar, scalar_list=list(h.scalar_list),
                    range=list(h.plot.module_manager.scalar_lut_manager
                               .data_range) if h.plot else None)
            for n, h in helpers().items()}
    info["file"] = viewer.files[viewer.file_count]
    with open(os.path.join(OUT, "viewer.json"), "w") as f:
        json.dump(info, f)
    os._exit(0)

do_after(1000, wait)
'''


def _viewer_missing():
    """Why the real viewer cannot run here, or None."""
    try:
        import mayavi  # noqa: F401
        import pyface.qt  # noqa: F401
    except Exception as e:      # ImportError, or no Qt binding
        return "Mayavi with a Qt binding is not installed (pip install " \
            "geosph[viewer]): %s" % e
    if not shutil.which("xvfb-run"):
        return "xvfb-run not found (apt-get install xvfb)"
    r = subprocess.run(["xvfb-run", "-a", sys.executable, "-c",
                        "from pyface.qt import QtGui; "
                        "QtGui.QApplication([])"],
                       capture_output=True, text=True, timeout=120)
    if r.returncode < 0 or r.returncode > 128:
        # killed by a signal (xvfb-run passes on 128 + N): Qt crashed,
        # which is a broken install, not a missing display
        pytest.fail("Qt crashed as its application started (status %d): "
                    "%s; PyQt5 5.15.12 does (install.sh replaces it)"
                    % (r.returncode, r.stderr.strip().splitlines()[-1:]))
    if r.returncode:
        return "Qt cannot open the virtual display: %s" % \
            r.stderr.strip().splitlines()[-1:]
    return None


def test_viewer_screenshot_under_xvfb(run_dir, tmp_path):
    why = _viewer_missing()
    if why:
        pytest.skip(why)
    script = tmp_path / "snap.py"
    script.write_text(SNAP)
    env = dict(ENV, GEOSPH_SNAP_OUT=str(tmp_path))
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24",
                        "pysph", "view", str(run_dir), str(script)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert (tmp_path / "viewer.json").exists(), r.stderr[-3000:]
    info = json.loads((tmp_path / "viewer.json").read_text())
    soil = info["soil"]
    assert soil["scalar"] == "pressure"
    for name in ("p", "pressure", "q", "displacement_magnitude", "s00",
                 "s01", "s11", "s22", "eps_acc_p", "eps_vol", "ux", "uy"):
        assert name in soil["scalar_list"], name
    assert "part" in info["wall"]["scalar_list"]
    # the colour scale is the pressure of the file shown
    pa = load(info["file"])["arrays"]["soil"]
    pressure = -(pa.s00 + pa.s11 + pa.s22) / 3.0
    assert info["file"].endswith("_00400.hdf5")
    np.testing.assert_allclose(soil["range"],
                               [pressure.min(), pressure.max()], rtol=1e-6)

    from PIL import Image
    img = np.asarray(Image.open(tmp_path / "scene.png").convert("RGB"),
                     dtype=float)
    h, w, _ = img.shape
    plot = img[: int(0.9 * h), : int(0.75 * w)]     # no legend, no time
    bg = np.median(img.reshape(-1, 3), axis=0)       # the background
    # soil particles: not the background, and not grey (the walls are)
    chroma = plot.max(axis=2) - plot.min(axis=2)
    coloured = (np.abs(plot - bg).sum(axis=2) > 60) & (chroma > 30)
    assert coloured.mean() > 0.02, "no soil particles drawn"
    # viridis runs from dark purple (low) to yellow (high): the pressure
    # grows with depth, so the lowest particles are the brightest
    rows = np.flatnonzero(coloured.any(axis=1))
    top, bottom = rows[: len(rows) // 5], rows[-len(rows) // 5:]
    bright = plot.sum(axis=2)
    mean_top = bright[top][coloured[top]].mean()
    mean_bottom = bright[bottom][coloured[bottom]].mean()
    assert mean_bottom > mean_top + 150, (mean_top, mean_bottom)
    # the whole screen: the Qt window with its controls, not a black root
    screen = np.asarray(Image.open(tmp_path / "screen.png").convert("L"))
    assert (screen > 20).mean() > 0.2
    assert len(np.unique(screen)) > 50

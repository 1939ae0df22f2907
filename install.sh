#!/usr/bin/env bash
# Set up everything geosph needs on a Debian machine (run as root or with sudo):
# a compiler, OpenMPI and Zoltan, Xvfb and pocl from Debian; the Python
# dependencies, the test, viewer, export and OpenCL extras and the manual's
# tools (sphinx, furo); pyzoltan and PySPH 1.0b2 built against Debian's MPI
# and Zoltan; and geosph itself in editable mode.  Safe to run again:
# finished steps are skipped, so a second run does not rebuild PySPH.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PY="${PYTHON:-python3}"
say() { echo "[geosph install] $*"; }
# pip must be allowed to install into this Python (Debian's own refuses)
if "$PY" -c "import sys, sysconfig, os; sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_path('stdlib'), 'EXTERNALLY-MANAGED')) and sys.prefix == sys.base_prefix else 1)"; then
    echo "[geosph install] error: $("$PY" -c 'import sys; print(sys.executable)') is managed by Debian and refuses pip installs;" \
         "use a Python of your own (pyenv) or a venv: python3 -m venv ~/geosph-env && . ~/geosph-env/bin/activate && bash install.sh" >&2
    exit 2
fi

need_apt=()
# a C++ compiler (PySPH and the generated equations are built from
# source); MPI and Zoltan; Xvfb and the xcb libraries Qt needs for the
# viewer test; pocl, a CPU OpenCL driver, for the --opencl test
for pkg in build-essential libopenmpi-dev openmpi-bin libtrilinos-zoltan-dev xvfb \
           libxcb-icccm4 libxcb-keysyms1 libxcb-xinerama0 \
           pocl-opencl-icd ocl-icd-opencl-dev; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    say "installing Debian packages: ${need_apt[*]}"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

# pip, quiet; each of its warnings is shown once per run of this script
# (a package index or find-links folder named in the pip configuration
# that does not exist makes pip warn once for every package it looks up:
# those are summed up in one line)
export PIP_ROOT_USER_ACTION=ignore
seen="$(mktemp)"; trap 'rm -f "$seen"' EXIT
pipq() {
    { "$PY" -m pip install -q --disable-pip-version-check "$@" 2>&1 1>&3 |
        awk -v seen="$seen" '
            BEGIN { while ((getline line < seen) > 0) done[line] = 1 }
            /^WARNING: Location .* is ignored: it is neither a file nor a directory/ {
                missing++; next }
            !($0 in done) { print; done[$0] = 1; print $0 >> seen }
            END { note = "[geosph install] pip skipped package locations of its configuration that do not exist"
                  if (missing && !(note in done)) { print note; print note >> seen } }' >&2
    } 3>&1
}

if ! "$PY" -c "import setuptools, sys; sys.exit(int(setuptools.__version__.split('.')[0]) < 77)" 2>/dev/null ||
   ! "$PY" -c "import Cython, mako, mpi4py, h5py, matplotlib, scipy, pytest, xdist, cyarray, compyle, pytools, beaker, automan" 2>/dev/null; then
    say "installing build tools and Python dependencies"
    pipq "cython>=3" mako "setuptools>=77" wheel numpy scipy mpi4py h5py matplotlib pytest pytest-xdist cyarray compyle pytools Beaker automan
fi
# the optional extras the tests exercise: the viewer (geosph[viewer]) and
# readers for the exported files (geosph[export]); wheels, no build
if ! "$PY" -c "import mayavi, PyQt5, meshio, vtk, pyopencl" 2>/dev/null; then
    say "installing the viewer, export and OpenCL extras (mayavi, PyQt5, meshio, vtk, pyopencl)"
    pipq mayavi "PyQt5!=5.15.12" meshio vtk pyopencl
fi
# PyQt5 5.15.12 crashes as its application starts (reading Qt's settings),
# so the viewer cannot open: replace it by 5.15.11
if [ "$("$PY" -c 'from PyQt5.QtCore import PYQT_VERSION_STR as v; print(v)' 2>/dev/null)" = "5.15.12" ]; then
    say "replacing PyQt5 5.15.12, whose start-up crashes, by 5.15.11"
    pipq "PyQt5==5.15.11"
fi

# the manual's tools (python -m sphinx -b html docs docs/_build/html); its
# API page (autodoc, napoleon) and command-line page (docs/_ext) need
# nothing more than Sphinx and geosph itself
if ! "$PY" -c "import sphinx, furo" 2>/dev/null; then
    say "installing the manual's tools (sphinx, furo)"
    pipq sphinx furo
fi

# Zoltan as Debian ships it: headers under /usr/include/trilinos, library
# libtrilinos_zoltan.so (USE_TRILINOS selects that name).
export USE_TRILINOS=1
export ZOLTAN_INCLUDE=/usr/include/trilinos
export ZOLTAN_LIBRARY="$(dirname "$(ls /usr/lib/*/libtrilinos_zoltan.so | head -n 1)")"

if ! "$PY" -c "import pyzoltan.core.zoltan" 2>/dev/null; then
    say "building pyzoltan against Debian's Zoltan"
    pipq --no-build-isolation --no-binary pyzoltan pyzoltan
fi
if ! "$PY" -c "import pysph, pysph.parallel.parallel_manager" 2>/dev/null; then
    say "building PySPH 1.0b2 with Zoltan (about 3 minutes, once)"
    pipq --no-build-isolation --no-cache-dir --force-reinstall --no-deps --no-binary pysph "pysph==1.0b2"
fi
# checked from another folder: in the checkout itself "import geosph" finds
# the source tree whether or not it is installed (and the geosph command)
if ! (cd / && "$PY" -c "import geosph, sys; sys.exit(0 if geosph.__file__.startswith('$here') else 1)") 2>/dev/null ||
   ! command -v geosph >/dev/null 2>&1; then
    say "installing geosph (editable)"
    pipq --no-build-isolation --no-deps -e "$here"
fi
command -v pyenv >/dev/null 2>&1 && pyenv rehash 2>/dev/null || true
say "ready: $(cd / && "$PY" -c 'import pysph, geosph; print("pysph", pysph.__version__, "geosph", geosph.__version__)'), command $(command -v geosph)"

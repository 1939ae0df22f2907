"""Checks of user input, shared by every scene.

Each check either returns the (possibly converted) value or raises
:class:`UserError` with one line that names the option, the value, the
valid range and, where there is one, what would work.  Scenes call these
from ``consume_user_options`` so that bad input stops the run before any
particle is made or any step is taken; :class:`geosph.run.app.GeoApplication`
reports the error as ``geosph: error: ...`` and exits with status 2.

Limits that come from the scheme rather than from the meaning of an
option (stated here once, quoted in ``docs/robustness.rst``):

* :data:`MIN_ACROSS` -- fewest particles across any soil layer;
* :data:`MAX_WALL_MACH` -- fastest wall or fault movement, as a fraction of
  the material's sound speed (weakly compressible SPH);
* :data:`MAX_CFL` -- largest CFL factor ``a`` in ``dt = a h / c``.
"""
import glob
import math
import os
import shutil
import tempfile

from geosph.core.constants import GRAVITY
from geosph.core.errors import UserError

__all__ = ["MIN_ACROSS", "MAX_WALL_MACH", "MAX_CFL",
           "positive", "non_negative", "at_least", "open_fraction",
           "particles_across", "exclusive", "writable_dir", "wall_speed",
           "cfl_factor", "contact", "omp_schedule", "gpu_backend",
           "fresh_output_dir", "output_volume",
           "size_text", "at_rest_ratio"]


#: fewest particles across a soil layer: the kernel support is
#: 2 h = 3 dx wide for k_h = 1.5, and a layer that does not hold one full
#: support (plus its centre particle) has no particle with a complete
#: neighbourhood -- every particle is a boundary particle.
MIN_ACROSS = 4

#: fastest wall (or fault) speed as a fraction of the sound speed: weakly
#: compressible SPH assumes the loading is slow against the sound speed
#: (the usual Mach 0.1 rule).  Faster loading is an impact problem.
MAX_WALL_MACH = 0.1

#: largest CFL factor ``a`` accepted for ``dt = a h / c``, measured in
#: ``tests/test_extremes.py`` (an elastic block keeps its energy bounded
#: up to 0.8 and gains energy at 1.0; 0.5 keeps a margin; see
#: ``docs/robustness.rst``).
MAX_CFL = 0.5


def _number(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UserError("%s %r is not a number" % (name, value))
    if not math.isfinite(v):
        raise UserError("%s %r is not a finite number" % (name, value))
    return v


def _fmt(unit):
    return (" " + unit) if unit else ""


def positive(name, value, unit=""):
    """``value > 0``."""
    v = _number(name, value)
    if not v > 0:
        raise UserError("%s %g is invalid; valid: > 0%s" % (name, v, _fmt(unit)))
    return v


def non_negative(name, value, unit=""):
    """``value >= 0``."""
    v = _number(name, value)
    if not v >= 0:
        raise UserError("%s %g is invalid; valid: >= 0%s"
                        % (name, v, _fmt(unit)))
    return v


def at_least(name, value, minimum, unit=""):
    """``value >= minimum`` (integers are kept integers)."""
    v = _number(name, value)
    if not v >= minimum:
        raise UserError("%s %g is invalid; valid: >= %g%s"
                        % (name, v, minimum, _fmt(unit)))
    return value


def inclination(name, value):
    """An angle from the horizontal strictly between 0 and 90 degrees (a
    slope, a fault dip)."""
    v = _number(name, value)
    if not 0.0 < v < 90.0:
        raise UserError("%s %g is invalid; valid: 0 < %s < 90 degrees"
                        % (name, v, name.lstrip("-")))
    return v


def open_fraction(name, value):
    """``0 < value < 1``."""
    v = _number(name, value)
    if not 0 < v < 1:
        raise UserError("%s %g is invalid; valid: 0 < %s < 1"
                        % (name, v, name.lstrip("-")))
    return v


def particles_across(name, length, dx, minimum=MIN_ACROSS):
    """Number of particles ``length / dx`` across a layer; a layer with
    fewer than ``max(minimum, MIN_ACROSS)`` is refused with the coarsest
    ``dx`` that would do, and one that ``dx`` does not divide (the layer
    would be longer or shorter than asked) with a ``dx`` and a length
    that fit."""
    length = positive(name, length, "m")
    dx = positive("--dx", dx, "m")
    minimum = max(int(minimum), MIN_ACROSS)
    n = int(round(length / dx))
    if n < minimum:
        raise UserError(
            "%s = %g m holds only %d particles at dx = %g m; at least %d "
            "are needed across a layer (use dx <= %g m)"
            % (name, length, n, dx, minimum, length / minimum))
    if abs(length / dx - n) > 1e-6 * n:
        # the layer would be n dx long, not the length asked for
        raise UserError(
            "%s = %g m is not a whole number of particles at dx = %g m "
            "(%.4g); the layer would be %g m: give %s %g (%d particles) or "
            "a --dx that divides %g m" % (name, length, dx, length / dx,
                                          n * dx, name, n * dx, n, length))
    return n


def exclusive(options, *names):
    """At most one of the options ``names`` (``"--init-from"`` style) is
    set (not ``None``/``False``) in ``options``."""
    given = [n for n in names
             if getattr(options, n.lstrip("-").replace("-", "_"), None)
             not in (None, False)]
    if len(given) > 1:
        raise UserError("%s exclude each other; give only one"
                        % " and ".join(given))


def writable_dir(path, what="output folder"):
    """Create ``path`` if needed and check a file can be written in it."""
    path = os.path.abspath(path)
    if os.path.exists(path) and not os.path.isdir(path):
        raise UserError("%s %s is a file, not a folder" % (what, path))
    try:
        os.makedirs(path, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".geosph_probe_", dir=path)
        os.close(fd)
        os.remove(probe)
    except OSError as e:
        raise UserError("%s %s cannot be written (%s); choose another "
                        "with -d DIR" % (what, path, e.strerror or e))
    return path


def fresh_output_dir(path, fname, overwrite=False, remove=True,
                     resume_dir=None, keep=()):
    """Refuse an output folder that holds output files of an earlier run
    of ``fname`` (they would be analysed with this run's), or with
    ``overwrite`` remove them (when ``remove``: one process does) and
    what was made from them.  ``resume_dir``: the folder the message
    offers to ``--resume`` (default ``path``)."""
    from geosph.io.files import other_scene, output_count
    other = other_scene(path, fname)
    if other:
        # its summary.json and params.json would be replaced, its output
        # files left beside this run's
        raise UserError(
            "output folder %s holds a run of %s (%s.info); a %s run there "
            "would replace that run's summary and parameters: give another "
            "-d DIR (--overwrite replaces only a run of the same scene)"
            % (path, other, other, fname))
    old = sorted((f for f in glob.glob(os.path.join(path, fname + "_*"))
                  if f.endswith((".hdf5", ".npz")) and
                  output_count(f) is not None), key=output_count)
    if not old:
        return
    if not overwrite:
        raise UserError(
            "output folder %s already holds %d output files of an earlier "
            "run (%s ... %s); give another -d DIR, --resume %s to continue "
            "that run, or --overwrite to delete them first"
            % (path, len(old), os.path.basename(old[0]),
               os.path.basename(old[-1]), resume_dir or path))
    if not remove:
        return
    made = ("summary.json", "params.json", "settled_state.hdf5",
            "settled_state.json", "settling.csv")
    keep = {os.path.abspath(k) for k in keep if k}
    for f in old + [os.path.join(path, n) for n in made]:
        if os.path.abspath(f) in keep or os.path.abspath(
                os.path.splitext(f)[0] + ".hdf5") in keep:
            continue
        try:
            os.remove(f)
        except FileNotFoundError:
            pass
    # and what `geosph export` made of them in its default folders
    from geosph.io.export import remove_export
    for fmt in ("vtk", "xdmf"):
        remove_export(os.path.join(path, fmt), path)
        try:
            os.rmdir(os.path.join(path, fmt))   # only if nothing is left
        except OSError:
            pass


def size_text(nbytes):
    """``nbytes`` for a message: ``"1.23 MB"``."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6),
                        ("kB", 1e3)):
        if nbytes >= scale:
            return "%.3g %s" % (nbytes / scale, unit)
    return "%d bytes" % nbytes


def output_volume(n_files, bytes_each, path, fewer="--pfreq"):
    """The output files a run plans to write fit on the disk of ``path``:
    ``n_files`` of about ``bytes_each``.  ``fewer``: the option that writes
    fewer of them."""
    need = float(n_files) * bytes_each
    free = shutil.disk_usage(path).free
    if need > free:
        raise UserError("this run would write about %d output files of %s "
                        "(%s in all) into %s, which has %s free; write "
                        "fewer (%s) or give another -d DIR"
                        % (n_files, size_text(bytes_each), size_text(need),
                           path, size_text(free), fewer))


def wall_speed(name, speed, material, allow_zero=False):
    """A wall or fault speed: ``> 0`` and at most :data:`MAX_WALL_MACH`
    times the material's sound speed."""
    v = (non_negative if allow_zero else positive)(name, speed, "m/s")
    c = material.sound_speed
    if v > MAX_WALL_MACH * c:
        raise UserError(
            "%s %g m/s is above %g x the sound speed %.4g m/s of this "
            "material (the scheme is weakly compressible); use <= %.4g m/s, "
            "or a stiffer material" % (name, v, MAX_WALL_MACH, c,
                                       MAX_WALL_MACH * c))
    return v


def at_rest_ratio(value, material, depth, g=GRAVITY, name="--k0"):
    """The lateral ratio of a K0 start: ``jaky`` (``1 - sin(phi)``),
    ``material`` (the ratio this material takes at rest under oedometric
    loading, :meth:`~geosph.core.materials.DruckerPrager.k0_oedometric`: what a
    settling stage gives) or a number.  A state outside the yield cone
    anywhere down to ``depth`` is refused: its first step would be a
    plastic collapse onto the cone, not a start at rest.  ``material``
    may be the soil's :class:`~geosph.core.material_file.Layers`: each
    layer is checked down to its own base, under the weight of all the
    layers above.  Returns ``"jaky"``, ``"material"`` or the number."""
    if hasattr(material, "index_at"):
        inside = material.interfaces[material.interfaces < depth]
        for layer, base in zip(material, list(inside) + [depth]):
            m = layer.material
            # the depth at which this layer alone bears that stress
            alone = -float(material.vertical_stress(base, g)) / (m.rho * g)
            choice = at_rest_ratio(value, m, alone, g, name if len(
                material) == 1 else "%s (layer '%s')" % (name, layer.name))
        return choice
    text = str(value).strip().lower()
    if text == "material":
        return text
    if text == "jaky":
        k, what = material.k0_jaky, "Jaky's 1 - sin(phi) = %.4g" % \
            material.k0_jaky
    else:
        try:
            k = float(text)
        except ValueError:
            k = math.nan
        if not (math.isfinite(k) and k > 0):
            raise UserError("%s %r is invalid; valid: jaky, material or a "
                            "ratio sigma_h/sigma_v > 0" % (name, value))
        what = "%g" % k
    sv = -material.rho * g * depth
    low, high = material.lateral_ratio_range(sv)
    if not low * (1 - 1e-9) <= k <= high * (1 + 1e-9):
        raise UserError(
            "%s: K0 = %s puts the soil outside its yield cone at %g m "
            "depth (phi = %g deg, c = %g Pa); valid there: %.4g <= K0 <= "
            "%.4g, or '%s material' (the material's own at-rest ratio, "
            "%.4g there)" % (name, what, depth, material.phi, material.c,
                             low, high, name,
                             float(material.k0_oedometric(sv))))
    return text if text == "jaky" else k


def cfl_factor(value):
    """The CFL factor ``a``: ``0 < a <= MAX_CFL``."""
    v = _number("--cfl", value)
    if not 0 < v <= MAX_CFL:
        raise UserError("--cfl %g is invalid; valid: 0 < cfl <= %g (the "
                        "largest factor measured stable; the default 0.1 "
                        "is the paper's)" % (v, MAX_CFL))
    return v


def contact(name, value):
    """A wall contact: ``rough``, ``free`` or a friction angle in degrees
    (``0 <= delta < 90``); returns the friction coefficient."""
    from geosph.core.geometry import friction_coefficient
    try:
        return friction_coefficient(value)
    except ValueError as e:
        if "invalid" in str(e):
            raise UserError("%s: %s" % (name, e))
        raise UserError("%s %r is invalid; valid: 'rough', 'free' or a "
                        "wall friction angle 0 <= delta < 90 degrees"
                        % (name, value))


def omp_schedule(value):
    """``--omp-schedule``: ``KIND`` or ``KIND,CHUNK`` with ``KIND`` one of
    ``static``, ``dynamic``, ``guided`` and ``CHUNK`` a positive integer
    (``None``: not given)."""
    if value is None:
        return None
    parts = str(value).split(",")
    ok = 1 <= len(parts) <= 2 and parts[0].lower() in (
        "static", "dynamic", "guided")
    if ok and len(parts) == 2:
        try:
            ok = int(parts[1]) >= 1
        except ValueError:
            ok = False
    if not ok:
        raise UserError("--omp-schedule %s is invalid; valid: static, dynamic "
                        "or guided, optionally with a chunk size (e.g. "
                        "dynamic,64); geosph's default is static" % value)
    return value


def gpu_backend(opencl=False, cuda=False):
    """``--opencl`` / ``--cuda``: the Python package and a device must be
    there (PySPH would otherwise stop with a traceback from deep inside its
    set-up).  Returns the device's name, or ``None`` when neither is
    asked for."""
    if opencl:
        try:
            import pyopencl as cl
            devices = [d for p in cl.get_platforms() for d in p.get_devices()]
        except ImportError as e:
            raise UserError("--opencl needs pyopencl (%s); install it (pip "
                            "install pyopencl) and an OpenCL driver, or run "
                            "without --opencl" % e)
        except Exception as e:          # no ICD loader / no platform
            devices, why = [], str(e)
        else:
            why = "no device on any platform"
        if not devices:
            raise UserError("--opencl: no OpenCL device (%s); install a "
                            "driver (on a CPU: apt-get install "
                            "pocl-opencl-icd), or run without --opencl"
                            % why)
        return devices[0].name.strip()
    if cuda:
        try:
            import pycuda.driver as drv
            drv.init()
            count = drv.Device.count()
        except ImportError as e:
            raise UserError("--cuda needs pycuda (%s); install it (pip "
                            "install pycuda) with the CUDA toolkit, or run "
                            "without --cuda" % e)
        except Exception as e:          # no driver / no device
            raise UserError("--cuda: no CUDA device (%s); run without "
                            "--cuda" % e)
        if count == 0:
            raise UserError("--cuda: no CUDA device; run without --cuda")
        return drv.Device(0).name()
    return None

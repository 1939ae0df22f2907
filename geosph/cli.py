"""The ``geosph`` command.

``geosph list`` (or ``geosph run`` alone) lists the scenes in
``applications/`` with a line each; ``geosph --version`` prints the
version; ``geosph run NAME [options]`` runs one (also under
``mpirun -np N geosph run NAME``); ``geosph analyse NAME DIR`` redoes a
scene's analysis from its output files; ``geosph export DIR --format
vtk|xdmf`` writes the output for ParaView (:mod:`geosph.io.export`).
"""
import argparse
import os
import sys

from geosph.run.scenes import applications_dir, list_applications
from geosph.run.scenes import load_scene as _load

__all__ = ["main", "applications_dir", "list_applications"]

USAGE = """usage: geosph list | geosph run NAME [options] |
       geosph analyse NAME DIR | geosph export DIR [--format vtk|xdmf]
       [-o OUTDIR] | geosph study FILE [-d DIR] [--jobs N] |
       geosph --version

  geosph list             list the scenes (also: geosph run)
  geosph run NAME -h      the options of scene NAME
  geosph run NAME [...]   run scene NAME
  geosph analyse NAME DIR recompute the metrics and figures of scene NAME
                          from the output files in DIR, without rerunning
  geosph export DIR       write the output files in DIR for ParaView
                          (stress tensor, p, q, displacement magnitude)
  geosph study FILE       run the cases of a study file (docs/studies.rst)
"""


def main(argv=None):
    """The ``geosph`` command; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        sys.stdout.write(USAGE)
        return 0
    if argv[0] in ("--version", "-V"):
        from geosph import __version__
        print("geosph %s" % __version__)
        return 0
    if argv[0] in ("list", "scenes"):
        argv = ["run"]
    if argv[0] in ("analyse", "analyze"):
        return analyse(argv[1:])
    if argv[0] == "export":
        return export(argv[1:])
    if argv[0] == "study":
        from .study.cli import main as study
        return study(argv[1:])
    if argv[0] != "run":
        sys.stderr.write("geosph: error: unknown command %r\n%s"
                         % (argv[0], USAGE))
        return 2
    apps = list_applications()
    if len(argv) == 1 or argv[1] in ("-h", "--help"):
        print("geosph scenes (geosph run NAME -h for options):")
        for name, desc in apps.items():
            print("  %-20s %s" % (name, desc))
        return 0
    name = argv[1]
    if name not in apps:
        sys.stderr.write("geosph: error: no scene %r; available: %s\n"
                         % (name, ", ".join(apps) or "none"))
        return 2
    mod = _load(os.path.join(applications_dir(), name + ".py"))
    mod.main(argv[2:])
    return 0


def analyse(args):
    """``geosph analyse NAME DIR``: the scene module's ``analyse(DIR)``."""
    if args and args[0] in ("-h", "--help"):
        sys.stdout.write("usage: geosph analyse NAME DIR\n\nrecompute the "
                         "metrics and figures of scene NAME from the output "
                         "files in DIR, without rerunning\n")
        return 0
    if len(args) != 2:
        sys.stderr.write("geosph: error: usage: geosph analyse NAME DIR\n")
        return 2
    name, directory = args
    path = os.path.join(applications_dir(), name + ".py")
    if not os.path.exists(path):
        sys.stderr.write("geosph: error: no scene %r\n" % name)
        return 2
    mod = _load(path)
    if not hasattr(mod, "analyse"):
        sys.stderr.write("geosph: error: scene %r has no analysis\n" % name)
        return 2
    problem = _not_a_run_folder(name, directory)
    if problem:
        sys.stderr.write("geosph: error: geosph analyse %s %s: %s\n"
                         % (name, directory, problem))
        return 2
    try:
        mod.analyse(directory)
    except (ValueError, OSError) as e:
        sys.stderr.write("geosph: error: %s\n" % e)
        return 2
    except Exception as e:     # a file that is not what it should be
        sys.stderr.write("geosph: error: reading %s failed (%s: %s)\n"
                         % (directory, type(e).__name__, e))
        return 2
    return 0


def _not_a_run_folder(name, directory):
    """Why ``directory`` is not the output folder of a run of scene
    ``name`` (``None`` when it is one): the analyses read its output files
    and its ``params.json``."""
    from geosph.io.files import latest_output, other_scene
    if not os.path.isdir(directory):
        return "no such folder"
    if latest_output(directory, name) is None:
        # a settling stage's folder (the top folder's geostatic/) holds
        # geostatic.info; a column run's has geostatic_column.info
        stage = os.path.exists(os.path.join(directory, "geostatic.info"))
        if stage:
            return ("this is the settling stage of a run; its loading is "
                    "analysed in the folder above, %s"
                    % (os.path.dirname(os.path.abspath(directory))))
        other = other_scene(directory, name)
        if other:
            return ("this folder holds a run of %s (%s.info), not of %s"
                    % (other, other, name))
        return ("no output files of a %s run there (%s_<step>.hdf5); give "
                "the folder the run wrote into (its -d)" % (name, name))
    if not os.path.isfile(os.path.join(directory, "params.json")):
        return ("no params.json there (a run writes it before its first "
                "step; the analysis reads the run's settings from it)")
    return None


class _Parser(argparse.ArgumentParser):
    """argparse with geosph's one-line error and exit status 2."""

    def error(self, message):
        sys.stderr.write("geosph: error: %s\n" % message)
        sys.exit(2)


def export(args):
    """``geosph export DIR [--format vtk|xdmf] [-o OUTDIR]``."""
    p = _Parser(prog="geosph export", description="Write the PySPH output "
                "files of a geosph run for ParaView: VTK XML (.vtu files "
                "and a .pvd series per particle array) or XDMF with HDF5. "
                "Adds the stress tensor with named components, p, "
                "pressure = -p, q and the displacement magnitude.")
    p.add_argument("directory", metavar="DIR",
                   help="output folder of a run (or one output file)")
    p.add_argument("--format", choices=("vtk", "xdmf"), default="vtk",
                   help="vtk (default) or xdmf")
    p.add_argument("-o", "--output", default=None, metavar="OUTDIR",
                   help="where to write (default DIR/vtk or DIR/xdmf)")
    o = p.parse_args(args)
    from geosph.io.export import export as run_export
    try:
        written = run_export(o.directory, o.format, o.output)
    except (ValueError, OSError) as e:
        sys.stderr.write("geosph: error: %s\n" % e)
        return 2
    except Exception as e:     # a file that is not a PySPH output file
        sys.stderr.write("geosph: error: reading %s failed (%s: %s)\n"
                         % (o.directory, type(e).__name__, e))
        return 2
    for path in written:
        print("geosph: wrote %s" % path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

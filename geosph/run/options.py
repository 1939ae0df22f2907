"""The command line of a run: geosph's own run options and defaults on
PySPH's parser, the checks of PySPH's options a geosph scene cannot
honour, and helpers that read a recorded command (``params.json``'s,
quoted back when a resume is refused).  The command line itself is
parsed once, in :mod:`geosph.run.command_line`.
"""
import argparse
import os
import sys

from geosph.core.errors import UserError
from geosph.core.parallel import MPI_WAIT_MODES, SPIN_S
from geosph.run import validate
from geosph.run.progress import add_progress_options

__all__ = ["add_run_options", "check_run_options", "check_pysph_options",
           "CPU_SEARCHES", "HelpFormatter", "strip_options", "option_value",
           "strip_run_location", "recorded_state", "resume_elsewhere",
           "run_time_step", "check_time_step", "arrange_help", "HIDDEN"]


def strip_options(argv, names, flags=()):
    """``argv`` without the options in ``names`` and their values, and
    without the flags (options without a value) in ``flags``."""
    out, skip = [], False
    for a in argv or ():
        if skip:
            skip = False
            continue
        key = a.split("=")[0]
        if key in names:
            skip = "=" not in a
            continue
        if key in flags:
            continue
        out.append(a)
    return out


def option_value(argv, *names):
    """The value ``argv`` gives the option ``names`` (the last one given,
    in any of argparse's spellings), or ``None`` where it gives none: an
    option given with its default value is still given."""
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    p.add_argument(*names, dest="value", default=None)
    return p.parse_known_args(list(argv or ()))[0].value


def strip_run_location(argv):
    """``argv`` without the options that say where a run writes or what
    it continues (``-d``, ``--directory``, ``--resume``, ``--overwrite``):
    the options that make a run what it is."""
    return strip_options(argv, ("-d", "--directory", "--resume"),
                         flags=("--overwrite",))


def recorded_state(argv, init_from):
    """``argv`` with the folder of its ``--init-from`` replaced by the
    absolute state file ``params.json`` recorded (the path as typed was
    relative to where that run was started)."""
    if (not init_from or not os.path.isabs(init_from)
            or option_value(argv, "--init-from") is None):
        return list(argv)
    return ["--init-from", init_from] + strip_options(argv, ("--init-from",))


def resume_elsewhere(resume, output_dir):
    """The message refusing ``--resume DIR`` with ``-d`` another folder
    (the run's earlier files, its settings and its analysis are in DIR)."""
    return ("--resume %s continues the run in that folder and writes into "
            "it; -d %s names another one: leave -d out (or give -d %s)"
            % (resume, output_dir, resume))


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """PySPH's help formatter, which adds ``(default: ...)`` to every
    option, without the defaults that say nothing or mislead: ``None``
    (an option whose default the scene or scheme decides, and whose help
    says it), the switch that turns an on-by-default option off (it
    showed ``--no-kernel-correction ... (default: True)``), and a help
    that already names its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (action.default is None or "(default" in text or
                action.default is argparse.SUPPRESS or
                isinstance(action, (argparse._StoreFalseAction,
                                    argparse._HelpAction))):
            return text
        # one style for every option: "(default 0.1)"
        return text + " (default %(default)s)"


#: PySPH options a geosph run refuses or that mean nothing for a scene
#: (interactive interfaces, a post-processing hook, the output file name
#: the analyses rely on, kernels and time stepping geosph does not use):
#: left out of ``--help``, still parsed (and refused by name where used)
HIDDEN = ("--kernel", "--adaptive-timestep", "--no-adaptive-timestep",
          "--post-process", "--fname", "--interactive", "--xml-rpc",
          "--multiproc", "--octree-leaf-size", "--octree-elementwise-nnps",
          "--use-local-memory", "--zoltan-debug-level", "--rcb-lock",
          "--rcb-reuse", "--rcb-rectilinear", "--rcb-set-direction",
          "--zoltan-weights", "--output-dump-remote", "--reorder-freq",
          "--suppress-warnings")

#: options of how a run runs, shown together after the scene's own
RUN_OPTIONS = ("--help", "--directory", "--resume", "--overwrite", "--openmp",
               "--no-openmp", "--opencl", "--cuda", "--tf", "--timestep",
               "--allow-large-dt", "--max-steps", "--pfreq",
               "--disable-output", "--detailed-output", "--quiet",
               "--progress-every", "--mpi-wait")

#: the material options (geosph.run.material_options)
MATERIAL = ("E", "nu", "rho", "phi", "psi", "cohesion", "material")


def arrange_help(app):
    """``--help`` reads from the scene outwards: the scene's own options,
    its material, the numerics, how to run it, then the rest of PySPH's
    (without those in :data:`HIDDEN`), every default as ``(default X)``."""
    parser = app.arg_parse
    groups = parser._action_groups
    by_title = {g.title: g for g in groups}
    scene = by_title.get("User")
    numerics = by_title.get("SPH Scheme options")
    general = by_title.get("options") or by_title.get("optional arguments")
    run = parser.add_argument_group("running")
    groups.remove(run)
    material = argparse._ArgumentGroup(parser, "material (Drucker-Prager)")
    for action in parser._actions:
        if any(o in HIDDEN for o in action.option_strings):
            action.help = argparse.SUPPRESS
    for source, target, wanted in (
            (scene, material, lambda a: a.dest in MATERIAL),
            (general, run, lambda a: any(o in RUN_OPTIONS
                                         for o in a.option_strings))):
        if source is None:
            continue
        moved = [a for a in source._group_actions if wanted(a)]
        for a in moved:
            source._group_actions.remove(a)
            target._group_actions.append(a)
    first = []
    if scene is not None:
        scene.title = "%s options" % app.fname
        scene.description = None
        first.append(scene)
    if material._group_actions:
        first.append(material)
    if numerics is not None:
        numerics.title, numerics.description = "numerics", None
        first.append(numerics)
    first.append(run)
    if general is not None:
        general.title = "PySPH options"
    # a group with every option hidden would show as an empty heading
    groups[:] = first + [g for g in groups if g not in first and any(
        a.help is not argparse.SUPPRESS for a in g._group_actions)]


def add_run_options(app):
    """geosph's defaults of PySPH's options and its own run options on
    ``app.arg_parse`` (after PySPH has added its own)."""
    # the ghosts are refreshed by message (geosph.core.parallel) and the
    # walls' groups also run on ghost walls, so the halo needs two
    # kernel radii (plus the skin): two layers of cells one kernel
    # radius wide (the halo is rebuilt rarely, so the partition is
    # rebalanced at every rebuild)
    # OpenMP: each thread takes one contiguous block of every array in
    # every loop (PySPH's default hands out chunks of 64 on demand), so
    # a thread finds its particles and most of their neighbours in its
    # own cache from one loop to the next and the short per-particle
    # loops cost no chunk hand-out (benchmarks/README.md, section 3:
    # 6-16 % a step at 5k particles with 2 threads, 4-22 % at 20k)
    # GPU backends always in double precision: in single precision a
    # position near 10 m is resolved to 1e-6 m, about what a particle
    # moves in one step at the paper's wall speed (0.01 m/s x 1.3e-4 s
    # at dx = 0.1 m), so slow loading would be lost to round-off
    app.arg_parse.set_defaults(ghost_layers=2, parallel_scale_factor=1.0,
                                lb_freq=1, omp_schedule="static",
                                use_double=True)
    app.arg_parse.add_argument(
        "--allow-large-dt", action="store_true", dest="allow_large_dt",
        default=False,
        help="accept a --timestep above the CFL bound a h / c")
    app.arg_parse.add_argument(
        "--mpi-wait", choices=MPI_WAIT_MODES, default="sleep",
        dest="mpi_wait",
        help="how an MPI rank waits for the others: 'sleep' polls for "
        "up to %g ms, then sleeps between polls (on a VM a rank polling "
        "for a late one makes the hypervisor take more CPU time); 'poll' "
        "uses MPI's own waiting (default sleep)" % (1e3 * SPIN_S))
    add_progress_options(app.arg_parse)
    app.arg_parse.add_argument(
        "--resume", default=None, dest="resume", metavar="DIR",
        help="continue the run whose output is in DIR from its last "
        "output file, writing into DIR (with the same options)")
    app.arg_parse.add_argument(
        "--overwrite", action="store_true", default=False,
        dest="overwrite",
        help="delete the output files of an earlier run in the output "
        "folder before starting (without it such a folder is refused)")
    # options are matched in full: "--k0" is its own option, not the
    # start of "--k0-start", and a recorded command means what it says
    app.arg_parse.allow_abbrev = False
    parser = app.arg_parse
    # PySPH's usage line and description name a script and
    # "/path/to/your/python %prog": say how a geosph scene is run
    parser.prog = "geosph run %s" % app.fname
    parser.formatter_class = HelpFormatter
    what = app.description[:1].upper() + app.description[1:]
    parser.description = (
        "%s. In parallel: mpirun -np 2 geosph run %s [options] (MPI "
        "ranks), or --openmp (threads)." % (what, app.fname))

    def error(message):
        # argparse's own errors (unknown option, bad number): one line
        if app.rank == 0:
            sys.stderr.write("geosph: error: %s (-h lists the options)\n"
                             % message)
        sys.exit(2)
    parser.error = error


def check_run_options(app, o):
    """PySPH's run options and the output folder (before any work)."""
    if o.final_time is not None:
        validate.positive("--tf", o.final_time, "s")
    if o.freq is not None:
        validate.at_least("--pfreq", o.freq, 1)
    if o.max_steps is not None:
        # a run of no step has nothing to write or analyse
        validate.at_least("--max-steps", o.max_steps, 1)
    if getattr(o, "kernel", None) not in (None, "WendlandQuintic"):
        # wall layers, neighbour skin and the analyses assume its
        # support of 2 h
        raise UserError("--kernel %s is not supported; geosph uses "
                        "WendlandQuintic (support 2 h: the wall layers "
                        "and the analyses are laid out for it)"
                        % o.kernel)
    if getattr(o, "adaptive_timestep", None):
        raise UserError("--adaptive-timestep is not supported; geosph "
                        "steps at the CFL bound dt = a h / c (eq. 44; "
                        "--cfl sets a)")
    validate.positive("--rescale-dt", getattr(o, "rescale_dt", 1.0))
    if getattr(o, "rescale_dt", 1.0) > 1.0 and not getattr(
            o, "allow_large_dt", False):
        raise UserError("--rescale-dt %g makes the restart's time step "
                        "larger than the CFL bound it was written with; "
                        "valid: 0 < rescale <= 1 (or --allow-large-dt)"
                        % o.rescale_dt)
    if app.needs_output and getattr(o, "disable_output", False):
        fewer = ("--pfreq" if app.output_option == "--pfreq" else
                 "--pfreq or %s" % app.output_option)
        raise UserError("--disable-output: this scene reads its output "
                        "files for its results; use %s to write fewer"
                        % fewer)
    check_pysph_options(app, o)
    every = getattr(o, "progress_every", 10.0)
    if every is not None and not every >= 0:
        raise UserError("--progress-every %g is invalid; valid: >= 0 s"
                        % every)
    if getattr(o, "cfl", None) is not None:
        validate.cfl_factor(o.cfl)
    validate.exclusive(o, "--resume", "--restart-file")
    validate.omp_schedule(getattr(o, "omp_schedule", None))
    opencl = getattr(o, "with_opencl", False)
    cuda = getattr(o, "with_cuda", False)
    if (opencl or cuda) and app.num_procs > 1:
        # PySPH 1.0b2's parallel manager moves particles on the host
        # only (with device arrays it stops in its first update)
        raise UserError("--opencl / --cuda run on one process; this run "
                        "has %d MPI ranks: run the GPU on one rank, or "
                        "the ranks without --opencl / --cuda"
                        % app.num_procs)
    validate.gpu_backend(opencl=opencl, cuda=cuda)
    if getattr(o, "ghost_layers", 2) < 2:
        # the walls' groups run on ghost walls (GeoScheme.get_equations)
        raise UserError("--ghost-layers %g is too thin for geosph; valid: "
                        ">= 2 (the walls' values on a rank's ghosts are "
                        "computed from soil up to two kernel radii away)"
                        % o.ghost_layers)



#: the neighbour searches a geosph run may use on the CPU (each ran a
#: scene with the neighbour skin; the stratified ones lay out their
#: cells when built, before the skin widens the search, and crash)
CPU_SEARCHES = ("ll", "box", "sh", "esh", "ci", "sfc", "tree",
                "comp_tree")


def check_pysph_options(app, o):
    """PySPH options a geosph scene cannot honour, refused by name."""
    fname = getattr(o, "fname", app.fname)
    if fname != app.fname:
        # the analyses, --resume and --init-from find the files by name
        raise UserError("-o/--fname %s is not supported: this scene "
                        "names its output files %s_<step> and its "
                        "analysis reads them by that name; give another "
                        "folder with -d DIR instead" % (fname, app.fname))
    if getattr(o, "post_process", None):
        raise UserError("--post-process is not supported by geosph "
                        "scenes; 'geosph analyse NAME DIR' recomputes a "
                        "scene's results from its output files")
    if getattr(o, "n_damp", None) is not None:
        validate.at_least("--n-damp", o.n_damp, 0)
    gpu = getattr(o, "with_opencl", False) or getattr(o, "with_cuda",
                                                      False)
    nnps = getattr(o, "nnps", "ll")
    if not gpu and nnps not in CPU_SEARCHES:
        why = ("runs on a GPU backend only (with --opencl or --cuda)"
               if nnps == "gpu_octree" else
               "is not supported (its cells are laid out before "
               "geosph widens the search by the neighbour skin)")
        raise UserError("--nnps %s %s; valid on the CPU: %s (default ll)"
                        % (nnps, why, ", ".join(CPU_SEARCHES)))
    logfile = getattr(o, "logfile", None)
    if logfile:
        folder = os.path.dirname(os.path.join(
            os.path.abspath(o.output_dir), logfile))
        if folder != os.path.abspath(o.output_dir) and \
                not os.path.isdir(folder):
            raise UserError("--logfile %s: folder %s does not exist"
                            % (logfile, folder))


def run_time_step(app):
    """The step the command asks for: ``--timestep`` (checked against the
    CFL bound by :func:`check_time_step`) or the bound itself."""
    dt = app.options.time_step
    return float(dt if dt is not None else app.scheme.get_timestep())


def check_time_step(app):
    """Refuse a ``--timestep`` above the scheme's CFL bound (unless
    ``--allow-large-dt``)."""
    dt = app.options.time_step
    if dt is None:
        return
    s = app.scheme
    s.material.check_dt(dt, s.h, s.cfl, override=app.options.allow_large_dt)

"""Progress of a running stage: what runs, how far it is, time left, and
the quantity that tells whether the run is going well.

Every :class:`geosph.run.app.GeoApplication` gets a :class:`Progress`
post-step callback (nothing to do in a scene).  It prints, from rank 0
only and not at all with ``-q``::

    geosph: settling: 500 soil + 228 wall particles, dt 0.0001316 s, up to t = 0.8771 s
    geosph: settling  56% | step 1140 | t 0.15 s | 1.2 s elapsed, ~0.9 s left | KE/KE_peak 0.000434
    geosph: settling: done, 1540 steps in 1.5 s | KE/KE_peak 2.16e-07

The stage is ``settling`` when the scheme damps (the geostatic stage) and
``loading`` otherwise; a scene may name it with a ``progress_stage``
attribute.  The live quantity comes from the scene's
``progress_quantity(t)`` method (``t``: the simulated time reached), which
returns ``(label, value, fraction_done)`` or ``None`` for the default:

* while settling (a :class:`geosph.run.settle.KineticEnergySettling` stored as
  ``app.settling``): ``KE/KE_peak``, with the fraction done measured on a
  log scale between 1 and the stage's ``ke_ratio`` (the damped kinetic
  energy falls exponentially, so this fraction grows about linearly in
  time and the estimate of the time left is meaningful);
* otherwise the simulated time, with fraction ``t / tf``.

``fraction_done`` may be ``None`` (then ``t / tf`` is used).  The hook is
called on every rank at the same steps, so it may use collective MPI
operations (``app.allreduce_sum``).  Lines are printed at most every
``--progress-every`` seconds of wall-clock time (default 10).
"""
import math
import sys
import time

__all__ = ["Progress", "add_progress_options", "attach_progress",
           "format_duration"]

#: steps between two looks at the clock (all ranks look at the same steps)
CHECK_STEPS = 10


def format_duration(seconds):
    """``12.3 s`` under a minute, else ``m:ss`` or ``h:mm:ss``."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    if seconds < 59.95:
        return "%.1f s" % max(seconds, 0.0)
    s = int(round(seconds))
    h, s = divmod(s, 3600)
    m, s = divmod(s, 60)
    return "%d:%02d:%02d" % (h, m, s) if h else "%d:%02d" % (m, s)


def add_progress_options(parser):
    """Add ``--progress-every SECONDS`` to an argparse parser."""
    parser.add_argument(
        "--progress-every", type=float, default=10.0, dest="progress_every",
        metavar="SECONDS",
        help="seconds between progress lines (default 10; -q prints none)")


def attach_progress(app):
    """Create the :class:`Progress` of ``app`` and add it to its solver."""
    every = getattr(app.options, "progress_every", 10.0)
    if not every >= 0:
        raise ValueError("--progress-every %g is invalid; valid: >= 0 s"
                         % every)
    quiet = bool(getattr(app.options, "quiet", False))
    prog = Progress(app, every=every, quiet=quiet)
    app.solver.add_post_step_callback(prog)
    return prog


def _settling_quantity(settling):
    """``(label, value, fraction)`` of a kinetic-energy settling stage."""
    if not settling.history or settling.peak <= 0:
        return "KE/KE_peak", None, 0.0
    ratio = settling.history[-1][2] / settling.peak
    if ratio <= 0:
        return "KE/KE_peak", ratio, 1.0
    frac = math.log(ratio) / math.log(settling.ke_ratio)
    return "KE/KE_peak", ratio, min(max(frac, 0.0), 1.0)


class Progress:
    """Post-step callback printing the stage, the fraction done, the time
    left and the scene's live quantity (see the module docstring).

    Parameters
    ----------
    app : the running :class:`geosph.run.app.GeoApplication`
    every : seconds of wall-clock time between lines (0: at every check)
    quiet : print nothing (``-q``)
    stream : where to write (default ``sys.stdout``)
    """

    def __init__(self, app, every=10.0, quiet=False, stream=None):
        self.app = app
        self.every = float(every)
        self.quiet = bool(quiet)
        self.stream = stream
        self.printing = (not self.quiet) and app.rank == 0
        self.start = None
        self.last = None
        self.fraction = 0.0
        self.fraction0 = 0.0
        self.lines = 0

    # -- what is shown -----------------------------------------------------
    @property
    def stage(self):
        """``progress_stage`` of the scene, else settling/loading."""
        name = getattr(self.app, "progress_stage", None)
        if name:
            return name
        scheme = getattr(self.app, "scheme", None)
        return "settling" if getattr(scheme, "damping", 0.0) > 0 else \
            "loading"

    def quantity(self, t, tf):
        """``(label, value)`` from the scene's hook or the stage's default
        at simulated time ``t``; updates :attr:`fraction` (never backwards:
        a settling energy wobbles on its way down).  Called on every rank."""
        hook = getattr(self.app, "progress_quantity", None)
        q = hook(t) if hook is not None else None
        if q is None:
            settling = getattr(self.app, "settling", None)
            if settling is not None and hasattr(settling, "ke_ratio"):
                q = _settling_quantity(settling)
            else:
                q = ("t [s]", None, None)
        label, value, frac = q
        tfrac = t / tf if tf > 0 else 0.0
        frac = tfrac if frac is None else max(frac, tfrac)
        self.fraction = max(self.fraction, min(max(frac, 0.0), 1.0))
        return label, value

    def _write(self, text):
        stream = self.stream or sys.stdout
        stream.write(text + "\n")
        stream.flush()
        self.lines += 1

    @staticmethod
    def _value(label, value):
        if value is None:
            return ""
        if isinstance(value, float):
            return " | %s %.3g" % (label, value)
        return " | %s %s" % (label, value)

    # -- callback ----------------------------------------------------------
    def begin(self, solver):
        """Print the stage's first line (particles, time step, end time)."""
        self.start = self.last = time.time()
        # a resumed run starts part-way: time left from the progress made
        # since this process started
        self.fraction0 = min(max(solver.t / solver.tf, 0.0), 1.0) \
            if solver.tf > 0 else 0.0
        counts = ["%d %s" % (self.app.allreduce_sum(int((pa.tag == 0).sum())),
                             pa.name) for pa in self.app.particles]
        if self.printing:
            self._write("geosph: %s: %s particles, dt %.4g s, up to t = %.4g s"
                        % (self.stage, " + ".join(counts), solver.dt,
                           solver.tf))

    def __call__(self, solver):
        if self.start is None:
            self.begin(solver)
        if (solver.count + 1) % CHECK_STEPS:
            return
        now = time.time()
        due = self.printing and now - self.last >= self.every
        comm = self.app.mpi_comm
        if comm is not None:
            # rank 0's clock decides (a reduction, waited for as
            # --mpi-wait says)
            from mpi4py import MPI
            from geosph.core.parallel import allreduce
            due = allreduce(comm, bool(due) and comm.Get_rank() == 0,
                            MPI.MAX) > 0.0
        if not due:
            return
        t = solver.t + solver.dt   # the callback runs before t advances
        label, value = self.quantity(t, solver.tf)   # may be collective
        self.last = now
        if not self.printing:
            return
        elapsed = now - self.start
        f = self.fraction
        # no estimate until a thousandth is done (a run stopped early by
        # --max-steps with a far --tf would print centuries)
        done = f - self.fraction0
        left = elapsed * (1.0 - f) / done if done >= 1e-3 else None
        self._write("geosph: %s %3d%% | step %d | t %.4g s | %s elapsed, "
                    "~%s left%s" % (self.stage, int(100 * f),
                                    solver.count + 1, t,
                                    format_duration(elapsed),
                                    format_duration(left),
                                    self._value(label, value)))

    def finish(self, solver):
        """The stage's last line: steps taken and wall-clock time (call on
        every rank after the solve)."""
        if self.start is None:
            return
        label, value = self.quantity(solver.t, solver.tf)
        # a stage the step limit ended before its end time is not done
        limit = getattr(solver, "max_steps", None)
        cut = (limit is not None and solver.count >= limit
               and not reached_end(solver))
        if self.printing:
            self._write("geosph: %s: %s, %d steps in %s%s"
                        % (self.stage, "stopped at --max-steps %d at t = "
                           "%.4g s" % (limit, solver.t) if cut
                           else "done", solver.count,
                           format_duration(time.time() - self.start),
                           self._value(label, value)))


def reached_end(solver):
    """Whether ``solver`` stands at its final time (to round-off)."""
    return solver.tf - solver.t <= 1e-9 * max(1.0, abs(solver.tf))

"""Nothing lost: a run that is interrupted or goes unstable stops with a
message and keeps its last good output; a restarted run gets back the
memory of its callbacks.

:class:`SafeRun` installs atomic output files, the snapshot of the last
good state and the signal handling before the solve
(:mod:`geosph.run.restart` holds the pieces), and writes the final state
and the summary when the run stops early.
"""
import sys

from geosph.core.errors import UserError
from geosph.io.files import latest_output
from geosph.run.folder import wait_for_ranks
from geosph.run.options import run_time_step
from geosph.run.progress import reached_end
from geosph.run.restart import (Interrupter, Snapshot, install_atomic_output,
                                read_extra_state)

__all__ = ["SafeRun", "signal_name"]


class SafeRun:
    """The safety net of ``app``'s solve (a :class:`GeoApplication`)."""

    def __init__(self, app):
        self.app = app
        self.interrupter = None
        self.snapshot = None

    def nothing_to_continue(self):
        """A resumed run that already reached its end (its final time, or
        the --max-steps given) has no step to make: say so and leave its
        folder as it was -- output files, summary, figures and the wall
        time of the run that made them (exit status 0: the run is done)."""
        s = self.app.solver
        if not self.app.options.restart_file:
            return False
        at_end = reached_end(s)
        if not (at_end or s.count >= s.max_steps):
            return False
        if at_end:
            why = "reached its end (t = %g s, step %d)" % (s.t, s.count)
            hint = ""
        else:
            why = ("made the %d steps --max-steps allows (t = %g s of "
                   "%g s)" % (s.max_steps, s.t, s.tf))
            hint = "; give a larger --max-steps to go on"
        if self.app.rank == 0:
            print("geosph: nothing to continue: the run in %s already %s; "
                  "its output and summary are left as they are%s"
                  % (self.app.resume_dir(), why, hint))
        wait_for_ranks(self.app.mpi_comm, 10.0)
        if self.app.rank == 0:
            self.app.folder.remove_setup_files()
        return True

    def stateful_callbacks(self):
        """Callbacks carrying memory between steps (``get_state`` and
        ``set_state``), keyed by class name and position."""
        s = self.app.solver
        cbs = [c for c in s.pre_step_callbacks + s.post_step_callbacks
               if hasattr(c, "get_state") and hasattr(c, "set_state")]
        return {"%s_%d" % (type(c).__name__, i): c for i, c in enumerate(cbs)}

    def extra_state(self):
        return dict(scene=type(self).__name__, callbacks={
            k: c.get_state() for k, c in self.stateful_callbacks().items()})

    def restore_restart_state(self):
        """A restarted run: the file's scene checked, and the memory of
        the callbacks restored (a settling that had ended restores the end
        time it set)."""
        restart = self.app.options.restart_file
        if not restart:
            return
        state = read_extra_state(restart) if self.app.rank == 0 else None
        if self.app.mpi_comm is not None:
            state = self.app.mpi_comm.bcast(state, root=0)
        scene = state.get("scene")
        if scene not in (None, type(self).__name__):
            raise UserError("%s was written by scene %s, not %s; resume "
                            "it with that scene" % (restart, scene,
                                                    type(self).__name__))
        cbs = self.stateful_callbacks()
        for k, v in state.get("callbacks", {}).items():
            if k in cbs:
                cbs[k].set_state(v)

    def restart_step(self):
        """A restarted run's time, step count and step, the same on every
        rank: the step is this command's (``--timestep``, checked against
        the CFL bound, or the bound), not the file's, which may be a step
        shortened to land on an output or the old final time."""
        app = self.app
        s = app.solver
        if app.mpi_comm is not None:
            # PySPH sets the restart time and step on rank 0 only
            s.t, s.dt, s.count = app.mpi_comm.bcast(
                (float(s.t), float(s.dt), int(s.count)), root=0)
        s.dt = run_time_step(app) * float(
            getattr(app.options, "rescale_dt", 1.0) or 1.0)

    def prepare(self):
        """Atomic output, callback state from a restart file, the snapshot
        of the last good state and the signal handling."""
        solver = self.app.solver
        self.app.folder.check_output_volume()
        self.app.folder.clear_earlier_run()
        install_atomic_output(solver, self.extra_state)
        if self.app.options.restart_file:
            self.app._message("continuing from %s (t = %g s, step %d)"
                              % (self.app.options.restart_file, solver.t,
                                 solver.count))
        if self.app.comm is not None:
            # PySPH's command manager (interactive control) broadcasts every
            # step under MPI; geosph does not use it: every 100th step
            solver.command_interval = max(solver.command_interval, 100)
        #: the step this process started from (non-zero when resumed)
        self.app._start_count = int(solver.count)
        self.interrupter = Interrupter(self.app.mpi_comm)
        self.snapshot = Snapshot(self.app)
        solver.add_pre_step_callback(self.interrupter)
        solver.add_pre_step_callback(self.snapshot)

    def stop_interrupted(self, e):
        """Write the current (step-boundary) state, record, exit 128+sig."""
        app = self.app
        app.solver.dump_output()
        stats = app.run_statistics()
        if app.rank == 0:
            last = latest_output(app.output_dir, app.fname)
            sys.stderr.write("geosph: %s at t = %g s, step %d; state written "
                             "to %s; continue with --resume %s (and the "
                             "same options)\n"
                             % (e, app.solver.t, app.solver.count, last,
                                app.resume_dir()))
            stats.update(scene=app.scene_name(), status="interrupted",
                         signal=signal_name(e.signum), last_output=last,
                         resume="--resume %s" % app.resume_dir())
            app.write_summary(stats)
        app.folder.tidy()
        sys.exit(128 + e.signum)

    def stop_unstable(self, e):
        """Report, write the last good state (the latest snapshot: at
        most ``Snapshot.every`` steps before the failing one), record how
        the run ended, exit 3."""
        self.snapshot.write(self.app.solver, self.snapshot.extra_state)
        stats = self.app.run_statistics()
        if self.app.rank == 0:
            last = latest_output(self.app.output_dir, self.app.fname)
            sys.stderr.write("geosph: error: %s\n" % e)
            sys.stderr.write("geosph: last good state: %s\n" % last)
            stats.update(scene=self.app.scene_name(), status="unstable",
                         unstable=e.info, last_good_output=last)
            self.app.write_summary(stats)
        self.app.folder.tidy()
        sys.exit(3)


def signal_name(signum):
    """``"SIGTERM"`` for 15."""
    import signal
    return signal.Signals(signum).name

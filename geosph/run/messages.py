"""geosph's own lines on the terminal: each begins with ``"geosph: "``."""

from geosph.run.compiles import compiles

__all__ = ["say", "report", "setup_line"]

#: PySPH's start-up lines that geosph's own lines restate: logged, not
#: printed ("No of particles:" blocks too)
BANNER_LOGGED_ONLY = ("Generating output in ", "Run took: ")


def say(text):
    """Print one line of geosph's output, beginning with "geosph: " as
    every line of a run does (analyses and exports too)."""
    print("geosph: " + text)


def setup_line(seconds, compiled):
    """The set-up line geosph prints: its time, and whether it compiled
    generated code (on any rank)."""
    text = "geosph: set up in %.1f s" % seconds
    if compiled:
        text += (" (compiling the equations: a first run of this code or "
                 "build; later runs reuse the compiled modules)")
    return text


def report(app, msg):
    """PySPH's messages: printed by rank 0 only (PySPH prints ranks 0
    and 1, the same lines twice, each behind "Rank N:"); every rank
    still logs them.  Its start-up banner, which geosph's own lines
    restate (the folder, the particle counts, the run's time), is
    logged only; its set-up time is printed as one geosph line that
    says when the equations were compiled in it; every printed line
    begins with "geosph:"."""
    from pysph.solver.application import logger
    compiled = None
    if msg.startswith("Setup took: "):
        # every rank says this at the same point of the set-up; the
        # rank that compiled may not be rank 0
        compiled = compiles() > getattr(app, "_compiles_at_start",
                                        compiles())
        if app.mpi_comm is not None:
            compiled = bool(app.mpi_comm.allreduce(int(compiled)))
    if app.num_procs > 1 and app.rank != 0:
        logger.info("Rank %d: %s" % (app.rank, msg))
        return
    if msg.startswith(BANNER_LOGGED_ONLY) or "No of particles:" in msg:
        logger.info(msg)
        return
    if compiled is not None:
        logger.info(msg)
        if not app.options.quiet:
            print(setup_line(float(msg.split()[2]), compiled))
        return
    if not msg.startswith("geosph") and "\n" not in msg:
        msg = "geosph: " + msg
    # printed once, so without PySPH's "Rank 0:" under MPI
    logger.info(msg)
    if not app.options.quiet:
        print(msg)

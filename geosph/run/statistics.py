"""What a run reports of itself in ``summary.json``: how it ended
(``status``), particle counts, steps, wall time and particle-steps per
second, ranks and threads."""
import os

import numpy as np
from compyle.config import get_config

from geosph.run.progress import reached_end

__all__ = ["run_statistics"]


def run_statistics(app):
    """Particle counts, steps, wall time and particle-steps per second."""
    solver = app.solver
    counts = {}
    for pa in app.particles:
        counts[pa.name] = int(app.allreduce_sum(
            int(np.count_nonzero(app.real_mask(pa)))))
    total = sum(counts.values())
    wall = getattr(app, "wall_time", None) or 0.0
    steps = int(solver.count)
    # a resumed run's wall time is this process's: so is its rate
    done = steps - getattr(app, "_start_count", 0)
    # a run cut short by --max-steps did not reach its end time: its
    # results are those of a partial loading
    short = steps >= solver.max_steps and not reached_end(solver)
    out = dict(status="stopped_at_max_steps" if short else "completed",
               particles=counts, particles_total=total, steps=steps)
    if short:
        out["t_planned"] = float(solver.tf)
    if done != steps:
        out["steps_this_run"] = done
    out.update(dt=getattr(app, "_step_dt", None) or float(solver.dt),
               t_end=float(solver.t),
               wall_time_s=wall,
               particle_steps_per_s=(total * done / wall
                                     if wall > 0 else None),
               ranks=app.num_procs,
               openmp=bool(get_config().use_openmp),
               omp_threads=(int(os.environ.get("OMP_NUM_THREADS", 0))
                            or os.cpu_count()) if get_config().use_openmp
               else 1)
    threads = getattr(app, "_threads", None)
    if threads is not None:     # chosen from the cores free (run.threads)
        out.update(omp_threads=threads.most,
                   omp_thread_changes=threads.changes)
    return out

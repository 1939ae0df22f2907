"""``pysph view`` for geosph output.

Every geosph run writes a ``mayavi_config.py`` into its output folder (the
PySPH hook :meth:`Application.customize_output`); ``pysph view DIR`` runs
it.  It calls :func:`configure`, which

* adds the derived quantities of :func:`geosph.io.export.derived_fields` --
  ``p`` (mean stress, tension positive), ``pressure = -p``, ``q`` and
  ``displacement_magnitude`` -- to the scalar menu of each particle array,
  beside the stored ones (``s00, s01, s11, s22``, ``eps_acc_p``,
  ``eps_vol``, ``ux``, ``uy``, ``u``, ``v``, ``rho``, ``material`` (each
  particle's material: for a layered soil its layer from the top, 0
  first) and, for walls, ``part``, ``mu``, ``slid``; a layer marker where
  a scene stores one);
* colours the soil by ``pressure`` with its legend and the time, and
  shows the walls in dark grey (Mayavi's default view already looks at
  the x-y plane of these plane-strain scenes).

The viewer needs Mayavi and a Qt binding: ``pip install geosph[viewer]``
(see ``docs/viewer.rst`` for the Qt pitfalls and a headless run).
"""
import os

from geosph.io.export import derived_fields

__all__ = ["CONFIG", "write_config", "configure", "DERIVED"]

#: derived scalars offered in the viewer's menu
DERIVED = ("p", "pressure", "q", "displacement_magnitude")

#: the ``mayavi_config.py`` geosph writes (run by ``pysph view``)
CONFIG = '''\
# Written by geosph: `pysph view` runs this file from the output folder.
# It adds p, pressure = -p, q and displacement_magnitude to the scalar menu
# and colours the soil by pressure.  Edit freely: geosph never overwrites it.
try:
    from geosph.io.viewer import configure
except ImportError as e:
    print("geosph viewer configuration skipped: %s" % e)
else:
    configure(viewer, particle_arrays, scene)
'''


def write_config(app):
    """Write :data:`CONFIG` as ``mayavi_config.py`` in the output folder of
    ``app`` (rank 0; an existing file, maybe edited, is kept)."""
    if getattr(app, "rank", 0) != 0:
        return None
    path = os.path.join(app.output_dir, "mayavi_config.py")
    if not os.path.exists(path):
        with open(path, "w") as f:
            f.write(CONFIG)
    return path


def _adder(name):
    """A ``ParticleArrayHelper._add_NAME`` method: compute the derived
    field of the array being shown and store it as a property."""

    def add(self, pa):
        values = derived_fields(pa).get(name)
        if values is None:
            return
        if name in pa.properties:       # PySPH arrays carry a "p" of zeros
            pa.get(name, only_real_particles=False)[:] = values
        else:
            pa.add_property(name, data=values)
            if len(pa.output_property_arrays) > 0:
                pa.add_output_arrays([name])
            self.updated = True
    add.__name__ = "_add_" + name
    return add


def configure(viewer, particle_arrays, scene=None, scalar="pressure",
              soil=("soil",)):
    """Set up a running :class:`pysph.tools.mayavi_viewer.MayaviViewer`
    for geosph arrays (what ``mayavi_config.py`` calls).

    ``scalar`` colours the arrays named in ``soil``; the other arrays
    (walls) are drawn in grey.
    """
    if isinstance(particle_arrays, dict):     # the viewer's namespace: by
        particle_arrays = particle_arrays.values()   # index and by name
    helpers = list({id(h): h for h in particle_arrays}.values())
    for helper in helpers:
        cls = type(helper)
        for name in DERIVED:
            if not hasattr(cls, "_add_" + name):
                setattr(cls, "_add_" + name, _adder(name))
        pa = helper.particle_array
        have = [n for n in DERIVED if n in derived_fields(pa)]
        helper.extra_scalars = sorted(set(list(helper.extra_scalars) +
                                          have))
        helper.list_all_scalars = False
        helper._list_all_scalars_changed(False)
        if helper.name in soil:
            helper.trait_set(scalar=scalar if scalar in have else
                             helper.scalar, show_legend=True,
                             show_time=True)
        elif helper.plot is not None:
            helper.plot.actor.mapper.scalar_visibility = False
            helper.plot.actor.property.color = (0.25, 0.25, 0.25)

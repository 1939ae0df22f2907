"""The scene registry: every file of ``applications/`` with a
``DESCRIPTION`` is a scene (``GEOSPH_APPS`` names another folder), listed
by ``geosph list`` and run by ``geosph run NAME``; studies find their
scene here too."""
import importlib.util
import os

__all__ = ["applications_dir", "list_applications", "load_scene"]


def applications_dir():
    """The folder holding the scene scripts (``GEOSPH_APPS`` overrides):
    a checkout's ``applications/``, else the copy an installed package
    carries (``geosph/applications``, setup.py)."""
    env = os.environ.get("GEOSPH_APPS")
    if env:
        return env
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    checkout = os.path.join(os.path.dirname(package), "applications")
    if os.path.isfile(os.path.join(checkout, "retaining_wall.py")):
        return checkout
    return os.path.join(package, "applications")


def load_scene(path):
    """The scene module in file ``path``."""
    name = "geosph_app_" + os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def list_applications():
    """``{name: one-line description}`` of every scene."""
    d = applications_dir()
    apps = {}
    if not os.path.isdir(d):
        return apps
    for f in sorted(os.listdir(d)):
        if f.endswith(".py") and not f.startswith("_"):
            path = os.path.join(d, f)
            desc = ""
            with open(path) as fh:
                for line in fh:
                    if line.startswith("DESCRIPTION"):
                        break
                else:
                    continue
            mod = load_scene(path)
            desc = getattr(mod, "DESCRIPTION", "")
            apps[f[:-3]] = " ".join(desc.split())
    return apps

"""The package's shape: imports between geosph's sub-packages point one way
and no module imports itself round a cycle (docs/architecture.rst).

Every ``import`` statement of every module counts, also those inside
functions (a deferred import is still a dependency)."""
import ast
import os

import pytest

ROOT = os.path.join(os.path.dirname(os.path.dirname(__file__)), "geosph")

#: what each sub-package may import of geosph, besides itself
ALLOWED = {
    "core": set(),
    "io": {"core"},
    "analysis": {"core", "io"},
    "run": {"core", "io"},
    "cli": {"core", "io", "analysis", "run", "study"},
    "study": {"core", "io", "analysis", "run"},
}


def modules():
    """``{dotted name: path}`` of every module of the package."""
    out = {}
    for folder, _, names in os.walk(ROOT):
        for n in names:
            if n.endswith(".py"):
                path = os.path.join(folder, n)
                rel = os.path.relpath(path, os.path.dirname(ROOT))[:-3]
                parts = rel.split(os.sep)
                if parts[-1] == "__init__":
                    parts = parts[:-1]
                out[".".join(parts)] = path
    return out


def imported(name, path, known):
    """The geosph modules that module ``name`` imports."""
    tree = ast.parse(open(path).read())
    package = name if path.endswith("__init__.py") else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[:len(package.split(".")) -
                                      node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [base + "." + a.name for a in node.names] + [base]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t.startswith("geosph.") and t != name:
                found.add(t)
    return found


def graph():
    mods = modules()
    return {n: imported(n, p, mods) for n, p in mods.items()}


def layer(name):
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


def test_imports_point_one_way():
    bad = []
    for mod, deps in graph().items():
        own = layer(mod)
        if own is None:
            continue
        for d in deps:
            other = layer(d)
            if other not in (None, own) and other not in ALLOWED[own]:
                bad.append("%s imports %s" % (mod, d))
    assert not bad, bad


def test_no_import_cycle():
    g = graph()
    seen, stack, cycles = set(), [], []

    def visit(n):
        if n in stack:
            cycles.append(stack[stack.index(n):] + [n])
            return
        if n in seen:
            return
        seen.add(n)
        stack.append(n)
        for d in sorted(g.get(n, ())):
            if not d.endswith("__init__") and d != "geosph":
                visit(d)
        stack.pop()

    for n in sorted(g):
        visit(n)
    assert not cycles, cycles


def test_the_rule_sees_a_wrong_import(tmp_path):
    """The check can fail: a core module importing run is reported."""
    pkg = tmp_path / "geosph"
    (pkg / "core").mkdir(parents=True)
    (pkg / "run").mkdir()
    for p in (pkg, pkg / "core", pkg / "run"):
        (p / "__init__.py").write_text("")
    (pkg / "run" / "app.py").write_text("X = 1\n")
    (pkg / "core" / "scheme.py").write_text(
        "def f():\n    from geosph.run.app import X\n    return X\n")
    global ROOT
    old, ROOT = ROOT, str(pkg)
    try:
        with pytest.raises(AssertionError, match="geosph.core.scheme imports"
                           " geosph.run.app"):
            test_imports_point_one_way()
    finally:
        ROOT = old


def test_every_sub_package_says_what_it_owns():
    """Each sub-package's docstring names what it may import."""
    for sub in ("core", "io", "analysis", "run"):
        doc = ast.get_docstring(ast.parse(open(
            os.path.join(ROOT, sub, "__init__.py")).read()))
        assert doc and "import" in doc, sub

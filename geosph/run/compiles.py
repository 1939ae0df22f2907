"""Counting the generated modules compyle compiles in this process, so the
set-up line can say when a run compiled its equations.

compyle has no hook for this: it decides to compile inside
``ExtModule.build`` (forced, or its module missing or stale).
:func:`watch_compiles` wraps that method once, counting a build exactly
when compyle would compile, whatever the log level.
``tests/test_cli.py::test_the_compile_count_hook_matches_compyle`` fails
if compyle's method changes the signature or the test this relies on.
"""

__all__ = ["watch_compiles", "compiles"]

_COUNT = [0]


def compiles():
    """How many modules compyle compiled in this process so far."""
    return _COUNT[0]


def watch_compiles():
    """Wrap compyle's ``ExtModule.build`` to count compiles (once)."""
    from compyle.ext_module import ExtModule
    if getattr(ExtModule.build, "geosph_counts", False):
        return
    build = ExtModule.build

    def counted_build(self, force=False):
        if force or self.should_recompile():
            _COUNT[0] += 1
        return build(self, force)
    counted_build.geosph_counts = True
    ExtModule.build = counted_build

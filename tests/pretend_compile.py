"""Run ``geosph`` with compyle pretending, on one rank, that the first
generated module it loads had to be compiled (nothing is compiled: the
modules must be in the cache already).

    GEOSPH_PRETEND_COMPILE_RANK=1 mpirun -np 2 python tests/pretend_compile.py run SCENE ...
"""
import os
import runpy
import sys

from compyle.ext_module import ExtModule

rank = int(os.environ.get("OMPI_COMM_WORLD_RANK",
                          os.environ.get("PMI_RANK", "0")))
if rank == int(os.environ.get("GEOSPH_PRETEND_COMPILE_RANK", "0")):
    load_built = ExtModule.write_and_build
    pretended = []

    def write_and_build(self):
        if not pretended:
            pretended.append(self.src_path)
            self.build(force=True)      # what compyle calls to compile
        load_built(self)

    ExtModule.build = lambda self, force=False: None
    ExtModule.write_and_build = write_and_build

sys.argv = ["geosph"] + sys.argv[1:]
runpy.run_module("geosph.cli", run_name="__main__")

from setuptools import setup, find_packages

setup(
    name="geosph",
    version="0.1.0",
    description="Large-deformation elastoplastic SPH for geomaterials, on PySPH",
    long_description=open("README.rst").read(),
    # the scene scripts travel with the package (an installed geosph
    # finds them as geosph/applications; a checkout uses applications/)
    packages=find_packages(include=["geosph", "geosph.*"]) +
    ["geosph.applications"],
    package_dir={"geosph.applications": "applications"},
    python_requires=">=3.9",
    install_requires=[
        "pysph==1.0b2", "cyarray", "compyle", "numpy", "scipy", "mpi4py",
        "h5py", "matplotlib",
    ],
    extras_require={
        "test": ["pytest"],
        # `pysph view DIR`: Mayavi (brings VTK wheels) with a Qt binding;
        # on a server also `apt-get install xvfb` (docs/viewer.rst)
        "viewer": ["mayavi>=4.8", "PyQt5>=5.15"],
        # reading the `geosph export` files from Python (writing them
        # needs only h5py, already required)
        "export": ["meshio>=5", "vtk>=9"],
        # `--opencl`: PySPH's OpenCL backend (a driver such as Debian's
        # pocl-opencl-icd for CPUs)
        "opencl": ["pyopencl"],
    },
    entry_points={"console_scripts": ["geosph = geosph.cli:main"]},
)

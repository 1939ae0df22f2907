"""The one thing pyproject.toml cannot say next to a package search: the
scene scripts in applications/ travel with the package as
geosph.applications (an installed geosph finds them there; a checkout
uses applications/).  Everything else is in pyproject.toml."""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["geosph", "geosph.*"]) +
    ["geosph.applications"],
    package_dir={"geosph.applications": "applications"},
)

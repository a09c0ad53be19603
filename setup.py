"""Package layout that pyproject.toml alone cannot express.

The GLSL sources live in the top-level ``shaders/`` folder (the project's layout) and are installed
inside the package as ``toolkit.shaders``, so an installed vstk finds them at run time through
``importlib.resources``.
"""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["toolkit", "toolkit.*"]) + ["toolkit.shaders"],
    package_dir={"toolkit.shaders": "shaders"},
)

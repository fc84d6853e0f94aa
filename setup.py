"""Maps the design card's top-level folders onto one import package, ``graphwrit3r``.

pyproject.toml holds the metadata; this file only computes the package list, so a new
subpackage (a folder with ``__init__.py``) is picked up without editing a list by hand.
"""

from setuptools import find_packages, setup

PACKAGE_DIRS = {
    "graphwrit3r": "graphwrit3r",
    "graphwrit3r.schemas": "schemas",
    "graphwrit3r.model": "model",
    "graphwrit3r.server": "server",
    "graphwrit3r.clients": "clients",
}

PACKAGE_DATA = {
    "graphwrit3r.schemas": ["json/*.json", "vocab/*.txt", "vocab/*.csv"],
    "graphwrit3r.model": ["weights/default/*"],
    "graphwrit3r.server": ["static/*", "static/**/*"],
}


def _packages() -> list[str]:
    names = []
    for name, folder in PACKAGE_DIRS.items():
        names.append(name)
        names.extend(f"{name}.{sub}" for sub in find_packages(folder))
    return names


setup(packages=_packages(), package_dir=PACKAGE_DIRS, package_data=PACKAGE_DATA)

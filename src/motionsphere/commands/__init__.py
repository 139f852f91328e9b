"""Command groups of the ``motionsphere`` CLI that sit beside their layer.

Each module defines ``register(app)``, which adds its commands to the click group of
:mod:`motionsphere.cli`. Modules import the heavy parts of the toolkit inside the commands, so
``motionsphere --help`` stays fast.
"""

MODULES = ("compare", "variations", "editor", "calibrate", "library", "scenario")  # the order of the help

"""The UFL weak forms of fenics-filament (pure UFL: no mesh, no solver).

Installed as :mod:`fenics_filament.forms` (see ``pyproject.toml``).
"""

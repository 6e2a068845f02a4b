"""The UFL weak forms of fenics-filament (pure UFL: no mesh, no solver).

Installed as `fenics_filament.forms` (see ``pyproject.toml``).
"""

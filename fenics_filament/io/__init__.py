"""Output: summaries (JSON), HDF5 and XDMF, plots, the console's result block.

The writers only; the scene they describe is `fenics_filament.scene`.
"""

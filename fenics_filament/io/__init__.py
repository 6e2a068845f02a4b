"""Input and output: the scene (TOML in, validated), summaries (JSON), HDF5 and XDMF, plots.

`scene` imports neither dolfinx nor PETSc, so a scene
is validated before any JIT compilation starts.
"""

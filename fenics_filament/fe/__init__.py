"""The finite-element layer: the filament system, the problem builder, Newton, the coupling.

- :mod:`~fenics_filament.fe.system`: mesh, P1 (u_x, u_y, θ) space, supports, form pieces;
- :mod:`~fenics_filament.fe.problem`: composes F and J of static and time-step
  solves, the tangent choice and every SNES hook;
- :mod:`~fenics_filament.fe.newton`: SNES options, convergence test, checked solves;
- :mod:`~fenics_filament.fe.compiled`: the compiled Newton backend of a time step;
- :mod:`~fenics_filament.fe.coupling`: a potential's nodal V, ∇V, ∇∇V and its work;
- :mod:`~fenics_filament.fe.linearisation`: dense K, C, G of the linearised chain.
"""

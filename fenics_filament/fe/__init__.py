"""The finite-element layer: the filament system, the problem builder, Newton, the coupling.

- `system`: mesh, P1 (u_x, u_y, θ) space, supports, form pieces;
- `problem`: composes F and J of static and time-step
  solves, the tangent choice and every SNES hook;
- `newton`: SNES options, convergence test, checked solves;
- `compiled`: the compiled Newton backend of a time step;
- `coupling`: a potential's nodal V, ∇V, ∇∇V and its work;
- `linearisation`: dense K, C, G of the linearised chain.
"""

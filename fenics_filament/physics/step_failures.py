"""The failures of a time step that its callers handle (no dolfinx).

`StepFailure`: no substep refinement made the step converge. `NoiseCovarianceRefused`:
the step's thermal impulse covariance is not positive (Eq. (D19)). The stepper
(`fenics_filament.physics.overdamped`) raises the first, its noise
(`fenics_filament.physics.step_noise`) the second; the run layer catches both.
"""

from fenics_filament.fe.newton import NewtonFailure


class StepFailure(RuntimeError):
    """A time step that no substep refinement could make converge."""

    def __init__(self, system: int, step: int, depth: int, cause: NewtonFailure, hint: str):
        self.system, self.step, self.depth, self.residual = system, step, depth, cause.residual
        super().__init__(
            f"system {system}, step {step}: Newton failed even on substeps of 1/2^{depth} "
            f"of the step; last residual norm {cause.residual:.3e} ({hint})"
        )


class NoiseCovarianceRefused(StepFailure):
    """A step whose noise covariance 2kTΔt(C + ½ΔtK_soft) is not positive (Eq. (D19))."""

    def __init__(self, system: int, step: int, dt: float, stable: float):
        self.system, self.step, self.depth, self.residual = system, step, 0, float("nan")
        self.largest_step = stable
        RuntimeError.__init__(
            self,
            f"system {system}, step {step}: the thermal impulse covariance "
            f"2kT dt (C + dt K_soft/2) of implicit_euler_gibbs is not positive at "
            f"dt = {dt:g} s (compressed elements or a concave potential make K_soft "
            f"negative); lower time.dt below {stable:.3g} s",
        )

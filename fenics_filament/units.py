"""Units and physical constants (µm, s, pN; energies in pN·µm): docs/conventions.md."""

#: Boltzmann constant in pN·µm/K.
BOLTZMANN = 1.380649e-5


def thermal_energy(temperature: float) -> float:
    """k_B T in pN·µm for a temperature in kelvin (293 K → 4.0453e-3 pN·µm)."""
    return BOLTZMANN * temperature

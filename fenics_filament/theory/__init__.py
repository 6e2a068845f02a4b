"""Analytic results of the paper and the exact mode sums behind them.

Imports only numpy and scipy.  Modules, by responsibility:

* `.sums` — ``z_n = n pi / L0`` and series evaluation with error bounds;
* `.mho` — valley frequencies, ``phi``, modified harmonic oscillator (appendix B);
* `.valley` — valley approximation, flexible and semiflexible (sec. III, appendix A);
* `.strong_tension` — linear response, mode energies, excess-length sum and limits (sec. IV A);
* `.weak_tension` — modes in a tortuous valley (sec. IV B);
* `.persistence` — non-thermal persistence length, prestress (sec. V);
* `.thermal` — equipartition, continuum and discrete FE chain.

``fenics_filament.theory.ensemble`` (exact ``[f_n^2]`` for the sampled
ensembles) is a separate module, not re-exported here because it depends on
``fenics_filament.potentials``.  See docs/theory.md.
"""

from . import mho, persistence, strong_tension, sums, thermal, valley, weak_tension
from .mho import *  # noqa: F403
from .persistence import *  # noqa: F403
from .strong_tension import *  # noqa: F403
from .sums import *  # noqa: F403
from .thermal import *  # noqa: F403
from .valley import *  # noqa: F403
from .weak_tension import *  # noqa: F403

__all__ = [
    name
    for mod in (sums, mho, valley, strong_tension, weak_tension, persistence, thermal)
    for name in mod.__all__
]

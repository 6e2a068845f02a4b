"""The paper's theory figures from ``fenics_filament.theory`` (no simulation).

Run::

    .venv/bin/python demos/theory_figures.py --out results/theory_figures
    .venv/bin/mpirun -n 2 .venv/bin/python demos/theory_figures.py   # rank 0 draws, once

Writes PNGs:

* ``pinning.png`` — Fig. fig:pinning: bending energy per mode ``E_n^bend / T``
  versus ``q = xi z_n`` (A) for several pinning strengths ``E~ = V0^2 xi/(T tau)``
  at ``kappa = xi^2 tau``, (B) for ``tau = 0.1, 1, 5 tau0`` with
  ``tau0 = V0^2 xi / T`` and ``kappa = xi^2 tau0`` (Eqs. bending-answer, mode-storage).
* ``freedom.png`` — Fig. fig:freedom: pinned/thermal ratio and ``q*``.
* ``E_xi.png`` — Fig. fig:E-xi: weak-tension tortuosity energy versus ``xi z_n``.
* ``persistence.png`` — Fig. fig:Weak-tension-persistence: non-thermal
  persistence length versus tension (Eq. nonthermal-persistence-length-2).
* ``correlation.png`` — Fig. fig:Strong-tension-cor-fun: strong-tension tangent correlation.
* ``arclength.png`` — Fig. fig:arclength: valley-approximation and strong-tension
  excess length versus tension for the exponential-potential parameters.
* ``prestress.png`` — Fig. fig:Prestress: Eq. prestress versus tension.
* ``force_controlled.png`` — the two force-controlled parameter sets: limits vs exact sums.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mpi4py import MPI

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fenics_filament import theory as th  # noqa: E402
from fenics_filament.units import thermal_energy  # noqa: E402


def energy_per_mode(q, E_tilde, b):
    """``E^bend/T`` at ``q = xi z`` (Eq. bending-answer): ``b q^2 (1 + ratio)/(2 (1 + b q^2))``."""
    return b * q**2 / (2 * (1 + b * q**2)) * (1 + th.pinned_to_thermal_ratio(q, E_tilde, b))


def fig_pinning(out: Path) -> None:
    q = np.logspace(-2, 1.5, 400)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for E in (0.1, 1.0, 10.0, 100.0):
        ax[0].loglog(q, energy_per_mode(q, E, 1.0), label=rf"$\tilde E = {E:g}$")
    ax[0].axhline(0.5, color="k", lw=0.5, ls=":")
    ax[0].set(
        xlabel=r"$q = \xi z_n$", ylabel=r"$E^{\rm bend}_n / T$", title=r"(A) $\kappa = \xi^2\tau$"
    )
    for t in (0.1, 1.0, 5.0):  # tau / tau0; kappa = xi^2 tau0 -> b = 1/t, E~ = 1/t
        ax[1].loglog(q, energy_per_mode(q, 1 / t, 1 / t), label=rf"$\tau = {t:g}\,\tau_0$")
    ax[1].set(xlabel=r"$q = \xi z_n$", title=r"(B) $\kappa = \xi^2 \tau_0$, $\tau_0 = V_0^2\xi/T$")
    for a in ax:
        a.legend()
    fig.tight_layout()
    fig.savefig(out / "pinning.png", dpi=120)
    plt.close(fig)


def fig_freedom(out: Path) -> None:
    # caption: V0 = T/(2 xi), tau = sqrt(2 kappa V0)/xi  =>  E~ = sqrt(xi/l_P)/4, b = sqrt(l_P/xi)
    q = np.logspace(-2, 1.5, 400)
    fig, ax = plt.subplots(figsize=(5, 4))
    for lp_over_xi in (1.0, 14.0, 100.0):
        E, b = 0.25 / np.sqrt(lp_over_xi), np.sqrt(lp_over_xi)
        r = th.pinned_to_thermal_ratio(q, E, b)
        (line,) = ax.loglog(q, r, label=rf"$\ell_P/\xi = {lp_over_xi:g}$")
        qs = th.pinned_free_transition(E, b)
        ax.plot([qs], [1.0], "o", color=line.get_color())
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set(
        xlabel=r"$q = \xi z_n$", ylabel=r"$E^{\rm pin}/E^{\rm T}$", title=r"pinned/free, $q^\star$"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "freedom.png", dpi=120)
    plt.close(fig)


def fig_E_xi(out: Path) -> None:
    xi = np.logspace(-1.5, 1.5, 400)
    L0 = np.pi  # z_1 = 1: xi in units of 1/z_n
    kappa = tau = 1.0
    fig, ax = plt.subplots(figsize=(5, 4))
    E_fixedV = [th.tortuosity_bending_energy(1, L0, kappa, tau, 20 * (tau + kappa), x) for x in xi]
    c = 20 * (tau + kappa)  # fixed curvature V0/xi^2 = c
    E_fixedk = [th.tortuosity_bending_energy(1, L0, kappa, tau, c * x**2, x) for x in xi]
    ax.semilogx(xi, E_fixedV, label=r"$V_0 = 20(\tau+\kappa)$")
    ax.semilogx(xi, E_fixedk, label=r"$V_0/\xi^2 = 20(\tau+\kappa)$")
    ax.axvline(1.0, color="k", lw=0.5)
    ax.set(
        xlabel=r"$\xi z_n$", ylabel="tortuosity bending energy", title="resonance near $\\xi z_n=1$"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "E_xi.png", dpi=120)
    plt.close(fig)


def fig_persistence(out: Path) -> None:
    kappa = 1.3e10 * 4.3e-12
    tau = np.logspace(-4, 2, 200)
    fig, ax = plt.subplots(figsize=(5, 4))
    for xi in (0.5, 1.6, 5.0):
        lp = [th.nonthermal_persistence_length(kappa, t, 0.175, xi) for t in tau]
        ax.loglog(tau, lp, label=rf"$\xi = {xi:g}\,\mu$m")
    ax.set(xlabel=r"$\tau$ [pN]", ylabel=r"$\tilde\ell_P$ [$\mu$m]", title=r"$V_0 = 0.175$ pN")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "persistence.png", dpi=120)
    plt.close(fig)


def fig_correlation(out: Path) -> None:
    L0, tau, V0 = 20.0, 1.0, 0.175
    x = np.linspace(0, L0, 300)
    fig, ax = plt.subplots(figsize=(5, 4))
    for kappa, xi in ((0.0, 0.05), (0.0559, 1.6)):
        G = th.tangent_correlation_strong_tension(L0 / 2, x, L0, kappa, tau, V0, xi, n_max=4000)
        ax.plot(x - L0 / 2, G / G.max(), label=rf"$\kappa={kappa:g}$, $\xi={xi:g}$")
    Gl = th.tangent_correlation_large_tension(L0 / 2, x, L0, tau, V0, 0.05)
    ax.plot(x - L0 / 2, Gl / Gl.max(), "k:", label=r"Li$_2$ limit")
    ax.set(
        xlabel=r"$x_2 - x_1$ [$\mu$m]", ylabel=r"$G(x_1,x_2)/G(x_1,x_1)$", title="strong tension"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "correlation.png", dpi=120)
    plt.close(fig)


def fig_arclength(out: Path) -> None:
    L0, kappa, V0, xi = 20.0, 1.3e10 * 4.3e-12, 0.175, 1.6
    kT = thermal_energy(293.0)
    tau = np.logspace(-2, np.log10(50), 40)
    valley = [th.excess_length_semiflexible(L0, kappa, t, V0, xi, kT) for t in tau]
    valley_long = [th.excess_length_semiflexible_long(L0, kappa, t, V0, xi, kT) for t in tau]
    strong = [th.excess_length_strong_tension(L0, kappa, t, V0, xi) for t in tau]
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(tau, np.abs(valley), label="valley (exact sum)")
    ax.loglog(tau, np.abs(valley_long), "--", label="Eq. semiflexible-filament-length")
    ax.loglog(tau, strong, label="strong tension (force-controlled sum)")
    ax.set(xlabel=r"$\tau$ [pN]", ylabel=r"$|\Delta L|$ [$\mu$m]", title="Fig. arclength, theory")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "arclength.png", dpi=120)
    plt.close(fig)


def fig_prestress(out: Path) -> None:
    L0, kappa, V0, xi = 20.0, 1.3e10 * 4.3e-12, 0.175, 1.6
    tau = np.logspace(-2, np.log10(50), 30)
    p = [th.prestress(L0, kappa, t, V0, xi) for t in tau]
    pp = [th.prestress_as_printed(L0, kappa, t, V0, xi) for t in tau]
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(tau, p, label=r"$2(\Delta E^{\rm bend}+\Delta E^{\rm ten})/(L_0\xi^2)$")
    ax.loglog(tau, pp, "--", label="Eq. prestress as printed")
    ax.set(xlabel=r"$\tau$ [pN]", ylabel=r"prestress [pN/$\mu$m$^2$]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "prestress.png", dpi=120)
    plt.close(fig)


def fig_force_controlled(out: Path) -> None:
    """Exact sum vs printed limits at the paper's force-controlled parameters, versus kappa."""
    L0, V0, xi = 5.0, 1 / 256**2, 1.0
    kap = np.logspace(-4, 0, 60)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].loglog(
        kap, [th.excess_length_strong_tension(L0, k, 0.006, V0, xi) for k in kap], label="exact"
    )
    ax[0].axhline(
        th.excess_length_large_tension(L0, 0.006, V0, xi), color="C1", label="Eq. large-tension"
    )
    ax[0].axvline(1.3e10 * 4.3e-12, color="k", lw=0.5)
    ax[0].set(
        xlabel=r"$\kappa$ [pN$\mu$m$^2$]", ylabel=r"$\Delta L$ [$\mu$m]", title=r"$\tau=0.006$ pN"
    )
    ax[1].loglog(
        kap, [th.excess_length_strong_tension(L0, k, 0.0, V0, xi) for k in kap], label="exact"
    )
    ax[1].loglog(
        kap, [th.excess_length_large_bending(L0, k, V0, xi) for k in kap], label="Eq. large-bending"
    )
    ax[1].axvline(0.0125, color="k", lw=0.5)
    ax[1].set(xlabel=r"$\kappa$ [pN$\mu$m$^2$]", title=r"$\tau = 0$")
    for a in ax:
        a.legend()
    fig.tight_layout()
    fig.savefig(out / "force_controlled.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/theory_figures", help="output directory")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if MPI.COMM_WORLD.rank != 0:  # under mpirun: the figures are drawn once, by rank 0
        return
    out.mkdir(parents=True, exist_ok=True)
    figures = {
        fig_pinning: "pinning.png",
        fig_freedom: "freedom.png",
        fig_E_xi: "E_xi.png",
        fig_persistence: "persistence.png",
        fig_correlation: "correlation.png",
        fig_arclength: "arclength.png",
        fig_prestress: "prestress.png",
        fig_force_controlled: "force_controlled.png",
    }
    for fig, name in figures.items():
        fig(out)
        print(f"wrote {out / name}")


if __name__ == "__main__":
    main()

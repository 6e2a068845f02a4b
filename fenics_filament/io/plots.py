"""The figure of a run: one PNG per results folder, drawn from what is on disk.

`write_run_figures` is pure file-in/file-out: it reads ``summary.json``'s
content (passed in), the HDF5 time series and the stored system results of
``out`` and writes

- Brownian runs: ``excess_length.png`` — ΔL(t) of the filaments (at most
  `MAX_TRAJECTORIES`), the running mean after burn-in, the mean ± SE
  of the summary, every reference of ``summary["theory"]`` whose key starts
  with ``chain_`` or is ``continuum`` (labelled by key), and a histogram of
  ΔL after burn-in;
- athermal runs: ``excess_length.png`` — a histogram of the per-filament
  geometric ΔL against the ensemble mean ± SE and the exact mean
  ``theory.mean_excess_length`` (the paper's printed limit named in the legend);
- equilibrium runs: ``excess_length.png`` as for Brownian runs, over the recorded
  proposals of chain 0 (its time series hold only those);
- static runs: ``shape.png`` — the deformed centrelines (from
  ``systems/system_0000.json``) over the straight reference, magnified when
  the deflection is small (factor in the legend).

It never raises: a figure that cannot be drawn is left out (the caller
records the failure). Call it on one rank only.
"""

import json
import warnings
from pathlib import Path

import h5py
import numpy as np

#: At most this many ΔL trajectories are drawn (the histogram uses every filament).
MAX_TRAJECTORIES = 8

#: At most this many time points per drawn trajectory (evenly strided).
MAX_POINTS = 4000

#: At most this many ΔL values enter the Brownian histogram (evenly strided per filament).
MAX_HISTOGRAM_VALUES = 2_000_000


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend (no display needed, also under MPI)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def reference_lines(theory: dict | None) -> dict[str, float]:
    """The references a Brownian figure draws: ``chain_*`` and ``continuum`` floats."""
    if not isinstance(theory, dict):
        return {}
    return {
        key: float(value)
        for key, value in theory.items()
        if (key.startswith("chain_") or key == "continuum")
        and isinstance(value, int | float)
        and not isinstance(value, bool)
        and np.isfinite(value)
    }


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write and close ``fig``; its path."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


def _read_series(out: Path, systems: list[int]):
    """(time, [steps × filaments] ΔL) of each system's time series that exists."""
    series = []
    for k in systems:
        path = out / "timeseries" / f"system_{k:04d}.h5"
        if not path.exists():
            continue
        with h5py.File(path, "r") as h5:
            data = np.asarray(h5["excess_length"][...], dtype=float)
            if data.ndim == 1:
                data = data[:, None]
            if "time" in h5:
                t = np.asarray(h5["time"][...], dtype=float)
            else:
                t = float(h5.attrs.get("dt", 1.0)) * np.arange(1, len(data) + 1)
        series.append((t, data))
    return series


def brownian_figure(summary: dict, out: Path, xlabel: str = "t [s]") -> Path | None:
    scene = summary.get("scene", {})
    burn = int((scene.get("time") or {}).get("burn_in", 0))
    systems = [s["system"] for s in summary.get("systems", [])]
    series = _read_series(out, systems)
    if not series:
        return None
    plt = pyplot()
    fig, (ax, hist) = plt.subplots(
        1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [2.2, 1]}, sharey=True
    )
    drawn = 0
    for t, data in series:
        stride = max(1, len(t) // MAX_POINTS)
        for i in range(data.shape[1]):
            if drawn >= MAX_TRAJECTORIES:
                break
            ax.plot(t[::stride], data[::stride, i], lw=0.5, alpha=0.6, label=None)
            drawn += 1
    # Running mean over the filaments of every system, after burn-in.
    t0, _ = series[0]
    steps = min(len(d) for _, d in series)
    stacked = np.concatenate([d[:steps] for _, d in series], axis=1)
    if steps > burn:
        per_step = stacked[burn:].mean(axis=1)
        running = np.cumsum(per_step) / np.arange(1, len(per_step) + 1)
        stride = max(1, len(running) // MAX_POINTS)
        ax.plot(t0[burn:steps][::stride], running[::stride], "k-", lw=1.5, label="running mean")
    if burn > 0 and burn < len(t0):
        ax.axvline(t0[burn - 1], color="0.5", ls=":", lw=1, label="end of burn-in")
    el = summary.get("excess_length", {})
    if "mean" in el and np.isfinite(el.get("stderr", np.nan)):
        m, se = float(el["mean"]), float(el["stderr"])
        ax.axhspan(m - se, m + se, color="0.6", alpha=0.3, label=f"mean ± SE = {m:.3g} ± {se:.2g}")
    refs = reference_lines(summary.get("theory"))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, (key, value) in enumerate(refs.items()):
        c = colours[(j + 3) % len(colours)]
        ax.axhline(value, color=c, ls="--", lw=1.5, label=f"{key} = {value:.3g}")
        hist.axhline(value, color=c, ls="--", lw=1.5)
    n_filaments = stacked.shape[1]
    ax.set(
        xlabel=xlabel,
        ylabel="ΔL [µm]",
        title=f"excess length, {drawn} of {n_filaments} filaments shown",
    )
    ax.legend(fontsize=7, loc="upper right")
    values = [d[burn:] for _, d in series if len(d) > burn]
    if values:
        pooled = np.concatenate([v.ravel() for v in values])
        stride = max(1, len(pooled) // MAX_HISTOGRAM_VALUES)
        hist.hist(pooled[::stride], bins=50, orientation="horizontal", color="C0", alpha=0.7)
    hist.set(xlabel="count (after burn-in)", title="ΔL histogram")
    return save_figure(fig, out / "excess_length.png")


def athermal_figure(summary: dict, out: Path) -> Path | None:
    values = [
        f["excess_length_geometric"]
        for s in summary.get("systems", [])
        for f in s.get("filaments", [])
        if "excess_length_geometric" in f
    ]
    if not values:
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(values, bins=max(5, min(50, len(values) // 4)), color="C0", alpha=0.7)
    e = summary.get("ensemble", {})
    if "mean" in e:
        m, se = float(e["mean"]), float(e.get("standard_error", np.nan))
        label = f"ensemble mean = {m:.3g}" + (f" ± {se:.2g}" if np.isfinite(se) else "")
        ax.axvline(m, color="k", lw=1.5, label=label)
        if np.isfinite(se):
            ax.axvspan(m - se, m + se, color="0.6", alpha=0.3)
    theory = summary.get("theory") or {}
    exact = theory.get("mean_excess_length")
    if isinstance(exact, int | float):
        ax.axvline(exact, color="C3", ls="--", lw=1.5, label=f"exact mean = {exact:.3g}")
    paper = theory.get("paper") or {}
    if isinstance(paper.get("limit"), int | float):  # often far off: named, not drawn
        ax.plot(
            [], [], " ", label=f"paper's limit ({paper.get('equation', '')}): {paper['limit']:.3g}"
        )
    ax.set(
        xlabel="ΔL (geometric) [µm]",
        ylabel="filaments",
        title=f"athermal ensemble, {len(values)} filaments",
    )
    ax.legend(fontsize=7)
    return save_figure(fig, out / "excess_length.png")


def static_figure(summary: dict, out: Path) -> Path | None:
    stored = out / "systems" / "system_0000.json"
    if not stored.exists():
        return None
    lines = [np.asarray(c, dtype=float) for c in json.loads(stored.read_text())["centrelines"]]
    filament = summary.get("scene", {}).get("filament", {})
    x0, y0 = filament.get("origin", [0.0, 0.0])
    length = float(filament.get("length", 1.0))
    spacing = float(filament.get("spacing", 0.0))
    references = []
    for i, line in enumerate(lines):
        s = np.linspace(0.0, length, len(line))
        references.append(np.column_stack([x0 + s, np.full_like(s, y0 + i * spacing)]))
    deflection = max(float(np.max(np.abs(a - r))) for a, r in zip(lines, references, strict=True))
    factor = 0.1 * length / deflection if 0 < deflection < 0.01 * length else 1.0
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (line, ref) in enumerate(zip(lines, references, strict=True)):
        shown = ref + factor * (line - ref)
        ax.plot(ref[:, 0], ref[:, 1], color="0.6", ls="--", lw=1, label=None if i else "reference")
        ax.plot(shown[:, 0], shown[:, 1], "C0-", lw=2, label=None if i else "deformed")
    if factor != 1.0:
        ax.plot([], [], " ", label=f"displacement × {factor:.3g}")
    ax.set(xlabel="x [µm]", ylabel="y [µm]", title="static equilibrium")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    return save_figure(fig, out / "shape.png")


def equilibrium_figure(summary: dict, out: Path) -> Path | None:
    """An equilibrium run's ``excess_length.png``: the Brownian figure over proposals."""
    return brownian_figure(summary, out, xlabel="proposal after burn-in (chain 0)")


FIGURES = {
    "brownian": brownian_figure,
    "athermal": athermal_figure,
    "static": static_figure,
    "equilibrium": equilibrium_figure,
}


def write_run_figures(summary: dict, out) -> list[Path]:
    """The PNG(s) of a finished run in ``out``; ``[]`` if none could be drawn (never raises)."""
    try:
        draw = FIGURES.get(summary.get("mode"))
        if draw is None:
            return []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            path = draw(summary, Path(out))
        return [] if path is None else [path]
    except Exception:  # noqa: BLE001  (a figure must never cost the run)
        try:
            pyplot().close("all")
        except Exception:  # noqa: BLE001
            pass
        return []

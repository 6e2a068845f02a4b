#!/usr/bin/env python3
"""Side-by-side peer benchmark: Cytosim 1.0.5 on the project's main-job filament.

BENCHMARK-ONLY.  Cytosim is never a dependency of fenics-filament: this script
downloads its sdist from PyPI into a cache directory outside the repository,
patches a build copy, compiles ``sim`` and ``report`` once (CMake, Release,
DIM=2, one thread), runs a pinned filament under end tension and compares the
mean excess length with the equilibrium references.

Set-up (as the project's main job):
    L0 = 20 um, kappa = EI = 1.3e10 pN/um^2 * 4.3e-12 um^4 = 0.0559 pN um^2,
    T = 293 K (kT = 4.0453e-3 pN um), eta = 1e-3 pN s/um^2,
    minus end pinned (stiff spring to the origin, free rotation),
    plus end on a roller (stiff spring to the line y = 0, free in x),
    pulled by tau = 1 pN along +x (NEW_FIBER_END_FORCE patched to 1),
    excess length dL = L0 - (x_plus - x_minus).

Usage:
    nice -n 10 .venv/bin/python benchmarks/peers/cytosim_bench.py     # full table, ~4 min
    nice -n 10 .venv/bin/python benchmarks/peers/cytosim_bench.py --quick   # ~15 s
    ... --install-deps   (root only) apt-get install liblapack-dev libblas-dev
                          if BLAS/LAPACK are missing, instead of skipping.

It exits 0 with a line starting "SKIP:" if the sdist cannot be fetched or the
build fails.  Results and remarks: docs/peers.md.
Environment: CYTOSIM_CACHE (default ~/.cache/fenics-filament-peers).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import tarfile
import time
from pathlib import Path

try:
    import numpy as np
except ImportError:  # pragma: no cover
    print("SKIP: Cytosim peer benchmark not run: numpy missing (use the project venv)")
    sys.exit(0)

VERSION = "1.0.5"
CACHE = Path(os.environ.get("CYTOSIM_CACHE", Path.home() / ".cache" / "fenics-filament-peers"))
SDIST = CACHE / f"cytosim-{VERSION}.tar.gz"
SRC = CACHE / f"cytosim-{VERSION}-patched"
BUILD = CACHE / f"build-{VERSION}-d2"
SIM = BUILD / "bin" / "sim"
REPORT = BUILD / "bin" / "report"

# ---- physical set-up (pN, um, s) -------------------------------------------
L0 = 20.0
KAPPA = 1.3e10 * 4.3e-12  # pN um^2
KB = 1.380649e-23  # J/K
T = 293.0
KT = KB * T * 1e18  # pN um  (1 J = 1e18 pN um)
ETA = 1e-3  # pN s / um^2
TAU = 1.0  # pN
PIN_K = 1.0e4  # pN/um, pin spring (minus end)
ROLLER_K = 1.0e4  # pN/um, roller spring (plus end, y only)


def skip(msg: str) -> None:
    print(f"SKIP: Cytosim peer benchmark not run: {msg}")
    sys.exit(0)


def run(cmd, cwd=None, log=None, check=True):
    """Run a command at low priority; stream output into a log file."""
    full = ["nice", "-n", "10", *cmd] if shutil.which("nice") else list(cmd)
    with open(log, "w") if log else open(os.devnull, "w") as fh:
        p = subprocess.run(full, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT)
    if check and p.returncode != 0:
        raise RuntimeError(
            f"{' '.join(map(str, cmd))} failed (rc={p.returncode})"
            + (f", see {log}" if log else "")
        )
    return p.returncode


# ---- fetch / patch / build ---------------------------------------------------
def fetch_sdist() -> None:
    if SDIST.exists():
        return
    CACHE.mkdir(parents=True, exist_ok=True)
    cmd = [
        sys.executable,
        "-m",
        "pip",
        "download",
        "--no-deps",
        "--no-binary",
        ":all:",
        "--no-build-isolation",
        f"cytosim=={VERSION}",
        "-d",
        str(CACHE),
    ]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except Exception as exc:  # noqa: BLE001
        skip(f"pip download failed: {exc}")
    if p.returncode != 0 or not SDIST.exists():
        # --no-build-isolation needs setuptools; retry with isolation
        cmd.remove("--no-build-isolation")
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if p.returncode != 0 or not SDIST.exists():
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or [""]
        skip(f"could not download the cytosim=={VERSION} sdist from PyPI ({tail[0]})")


def have_lib(name: str) -> bool:
    for d in (
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/local/lib",
        "/usr/lib/aarch64-linux-gnu",
    ):
        if any(Path(d).glob(f"lib{name}.so")) or any(Path(d).glob(f"lib{name}.a")):
            return True
    return False


def ensure_deps(install: bool) -> None:
    for tool in ("cmake", "make", "g++"):
        if not shutil.which(tool):
            skip(f"`{tool}` not found")
    missing = [n for n in ("blas", "lapack") if not have_lib(n)]
    if missing and install and os.geteuid() == 0 and shutil.which("apt-get"):
        print("installing liblapack-dev libblas-dev with apt-get ...", flush=True)
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True)
        subprocess.run(
            [
                "apt-get",
                "install",
                "-y",
                "-qq",
                "--no-install-recommends",
                "liblapack-dev",
                "libblas-dev",
            ],
            capture_output=True,
        )
        missing = [n for n in ("blas", "lapack") if not have_lib(n)]
    if missing:
        skip(
            f"{'/'.join(missing)} development libraries missing "
            "(apt-get install liblapack-dev libblas-dev, or rerun with --install-deps)"
        )
    if not have_lib("ncurses") and not have_lib("curses"):
        skip("ncurses development library missing (apt-get install libncurses-dev)")


def patch_source() -> None:
    """Unpack a fresh build copy and apply the three patches."""
    if SRC.exists():
        shutil.rmtree(SRC)
    tmp = CACHE / "unpack"
    shutil.rmtree(tmp, ignore_errors=True)
    with tarfile.open(SDIST) as tf:
        if hasattr(tarfile, "data_filter"):
            tf.extractall(tmp, filter="data")
        else:
            tf.extractall(tmp)
    (tmp / f"cytosim-{VERSION}").rename(SRC)
    shutil.rmtree(tmp, ignore_errors=True)

    # 1. the constant fiber end force is compiled out by default
    fp = SRC / "src/sim/fiber_prop.h"
    txt = fp.read_text()
    old = "#define NEW_FIBER_END_FORCE  0"
    assert old in txt, "fiber_prop.h: NEW_FIBER_END_FORCE switch not found"
    fp.write_text(txt.replace(old, "#define NEW_FIBER_END_FORCE  1"))

    # 2./3. link the shared Debian BLAS/LAPACK (the static-first search would
    # pick libblas.a/liblapack.a, which need libgfortran.so, a gfortran-dev
    # file that is not installed; the shared libs pull libgfortran.so.5 in).
    cm = SRC / "CMakeLists.txt"
    txt = cm.read_text()
    for a, b in (
        ('link_libraries("gfortran")', '#link_libraries("gfortran")'),
        ("find_library(BLAS_LIB libblas.a blas", "find_library(BLAS_LIB blas"),
        ("find_library(LAPACK_LIB liblapack.a lapack", "find_library(LAPACK_LIB lapack"),
    ):
        assert a in txt, f"CMakeLists.txt: `{a}` not found"
        txt = txt.replace(a, b)
    cm.write_text(txt)


def build(jobs: int) -> None:
    if SIM.exists() and REPORT.exists():
        return
    try:
        patch_source()
    except (AssertionError, OSError, tarfile.TarError) as exc:
        skip(f"could not unpack/patch the sdist: {exc}")
    shutil.rmtree(BUILD, ignore_errors=True)
    BUILD.mkdir(parents=True)
    log = CACHE / "build.log"
    print(f"building Cytosim {VERSION} (DIM=2, -j{jobs}); log: {log}", flush=True)
    t0 = time.time()
    try:
        # NB: -DDIMENSION=2 produces a broken '-D-DDIM=2' flag in this sdist;
        # the dimension is passed through CMAKE_CXX_FLAGS instead.
        run(
            [
                "cmake",
                "-S",
                str(SRC),
                "-B",
                str(BUILD),
                "-DCMAKE_BUILD_TYPE=Release",
                "-DCMAKE_CXX_FLAGS=-DDIM=2",
                "-DMAKE_PLAY=OFF",
                "-DMAKE_TOOLS=ON",
                "-DMAKE_TESTS=OFF",
                "-DMAKE_PYSIM=OFF",
            ],
            log=str(log),
        )
        run(["make", f"-j{jobs}", "sim", "report"], cwd=str(BUILD), log=str(CACHE / "make.log"))
    except RuntimeError as exc:
        skip(f"build failed: {exc}")
    if not (SIM.exists() and REPORT.exists()):
        skip(f"build produced no sim/report executable (see {CACHE / 'make.log'})")
    print(f"built {SIM} in {time.time() - t0:.0f} s", flush=True)


# ---- references -----------------------------------------------------------
def continuum_dL() -> float:
    """Continuum equipartition: kT (a L coth(a L) - 1) / (4 tau), a = sqrt(tau/kappa)."""
    aL = math.sqrt(TAU / KAPPA) * L0
    return KT * (aL / math.tanh(aL) - 1.0) / (4.0 * TAU)


def chain_dL(nseg: int) -> float:
    """Equilibrium <dL> of Cytosim's own discrete chain (harmonic, exact in the
    small-angle limit): nseg rigid segments of length h, joint energy
    (kappa/h)(1 - cos theta) ~ kappa theta^2/(2h) (Cytosim's kappa/h^3 second
    differences), tension work tau*h*sum(1 - cos phi_k), minus end fixed, plus
    end y = h*sum(phi_k) = 0 (roller).  dL = (h/2) sum <phi_k^2>."""
    n, h = nseg, L0 / nseg
    K = np.zeros((n, n))
    i = np.arange(n - 1)
    K[i, i] += 1.0
    K[i + 1, i + 1] += 1.0
    K[i, i + 1] -= 1.0
    K[i + 1, i] -= 1.0
    K = KAPPA / h * K + TAU * h * np.eye(n)
    Ki = np.linalg.inv(K)
    v = Ki.sum(axis=1)
    C = Ki - np.outer(v, v) / v.sum()  # roller constraint sum(phi) = 0
    return KT * h / 2.0 * float(np.trace(C))


def cytosim_drag_per_length(radius=0.0125, drag_length=5.0) -> float:
    """Cytosim's default fiber drag (isotropic, per unit length): the whole-fiber
    cylinder formula 3 pi eta L / (ln(lc/(2r)) + 0.32), lc = min(L, drag_length),
    spread equally over the vertices (Fiber::dragCoefficientCylinder)."""
    lc = max(min(L0, drag_length), radius)
    return 3.0 * math.pi * ETA / (math.log(0.5 * lc / radius) + 0.32)


# ---- statistics -------------------------------------------------------------
def block_se(x: np.ndarray, nblocks: int = 20):
    """Mean and standard error from `nblocks` contiguous block means, and the
    integrated autocorrelation time (in samples) from the initial positive
    sequence, as a check that blocks are long compared with it."""
    x = np.asarray(x, float)
    m = len(x) // nblocks
    b = x[: m * nblocks].reshape(nblocks, m).mean(axis=1)
    se = b.std(ddof=1) / math.sqrt(nblocks)
    y = x - x.mean()
    var = y @ y / len(y)
    tint = 0.5
    for lag in range(1, min(len(y) // 4, 5000)):
        c = (y[:-lag] @ y[lag:]) / (len(y) - lag) / var
        if c <= 0.0:
            break
        tint += c
    return x.mean(), se, tint, m


# ---- one Cytosim run ----------------------------------------------------------
CONFIG = """% fenics-filament peer benchmark: pinned filament under end tension (2D)
set simul system
{{
    dim = 2
    time_step = {dt}
    viscosity = {eta}
    kT = {kT}
    random_seed = {seed}
    tolerance = {tol}
    precondition = {precond}
    verbose = 0
}}

% a zero-height rectangle: its surface is the line y = 0 (the roller)
set space line
{{
    shape = rectangle
}}
new line
{{
    length = 200, 0
}}

set fiber filament
{{
    rigidity = {kappa}
    segmentation = {seg}
    confine = plus_end, {kroll}, line
    end_force = plus_end, {tau} 0
{drag}}}

% the pin: a fixed Single (Picket, Hookean spring) holding the minus end
set hand pinhand
{{
    binding = 0, 0.05
    unbinding = 0, inf
}}
set single pin
{{
    hand = pinhand
    stiffness = {kpin}
    activity = fixed
}}

new filament
{{
    length = {L0}
    position = {half} 0
    direction = 1 0
    placement = anywhere
}}
new pin
{{
    position = 0 0
    attach = fiber1, 0, minus_end
}}

run {nsteps} system
{{
    nb_frames = {nframes}
}}
"""


def run_case(
    nseg: int,
    dt: float,
    nsteps: int,
    nframes: int,
    seed: int = 1,
    tol: float = 0.05,
    precond: int = 0,
    kpin: float = PIN_K,
    kroll: float = ROLLER_K,
    burn_time: float = 1.0,
    drag_4pi: bool = False,
) -> dict:
    """Write the .cym, run `sim` (one thread), extract the fiber ends from the
    trajectory with `report fiber:ends`, return statistics."""
    tag = f"n{nseg}_dt{dt:g}_s{nsteps}_seed{seed}_tol{tol:g}_p{precond}_k{kpin:g}" + (
        "_drag4pi" if drag_4pi else ""
    )
    drag = ""
    if drag_4pi:
        # isotropic drag per length = 4 pi eta (the project's transverse drag):
        # 3/(ln(lc/(2r)) + 0.32) = 4 with lc = drag_length = 5 um -> r = 2.5/e^0.43
        drag = f"    drag_length = 5\n    drag_radius = {2.5 / math.exp(0.43):.6f}\n"
    wd = CACHE / "runs" / tag
    shutil.rmtree(wd, ignore_errors=True)
    wd.mkdir(parents=True)
    (wd / "config.cym").write_text(
        CONFIG.format(
            dt=repr(dt),
            eta=ETA,
            kT=f"{KT:.7g}",
            seed=seed,
            tol=tol,
            precond=precond,
            kappa=f"{KAPPA:.6g}",
            seg=repr(L0 / nseg),
            kroll=kroll,
            tau=TAU,
            kpin=kpin,
            L0=L0,
            half=L0 / 2,
            nsteps=nsteps,
            nframes=nframes,
            drag=drag,
        )
    )
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    r0 = os.times()
    t0 = time.perf_counter()
    p = subprocess.run(
        ["nice", "-n", "10", str(SIM)],
        cwd=wd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    wall = time.perf_counter() - t0
    r1 = os.times()
    cpu = (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system)
    if p.returncode != 0 or not (wd / "objects.cmo").exists():
        raise RuntimeError(f"sim failed in {wd}:\n{p.stdout[-2000:]}")
    out = subprocess.run(
        [str(REPORT), "fiber:ends", "precision=8", "verbose=0"],
        cwd=wd,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rows = [ln.split() for ln in out.splitlines() if ln.strip() and not ln.startswith("%")]
    a = np.array(rows, dtype=float)
    # columns: class id length stateP posPX posPY dirPX dirPY stateM posMX posMY dirMX dirMY
    t = np.arange(len(a)) * (nsteps / nframes) * dt
    keep = t >= burn_time
    a, t = a[keep], t[keep]
    dL = L0 - (a[:, 4] - a[:, 9])
    mean, se, tint, blk = block_se(dL)
    pin = np.hypot(a[:, 9], a[:, 10])
    seg_len = a[:, 2]
    # segment lengths of the last 20 frames (Cytosim's length "repair" check)
    frames = ",".join(str(f) for f in range(max(0, nframes - 19), nframes + 1))
    pts = subprocess.run(
        [str(REPORT), "fiber:points", "precision=8", "verbose=0", f"frame={frames}"],
        cwd=wd,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    xy = np.array(
        [ln.split()[1:3] for ln in pts.splitlines() if ln.strip() and not ln.startswith("%")],
        dtype=float,
    )
    xy = xy.reshape(-1, nseg + 1, 2)
    hseg = np.linalg.norm(np.diff(xy, axis=1), axis=2)
    seg_err = float(np.abs(hseg / (L0 / nseg) - 1.0).max())
    (wd / "objects.cmo").unlink()  # keep the cache small
    msg = (wd / "messages.cmo").read_text(errors="replace")
    return dict(
        nseg=nseg,
        dt=dt,
        nsteps=nsteps,
        nframes=nframes,
        samples=len(dL),
        mean=mean,
        se=se,
        tint=tint,
        block=blk,
        wall=wall,
        cpu=cpu,
        us_wall=1e6 * wall / nsteps,
        us_cpu=1e6 * cpu / nsteps,
        pin_rms=float(np.sqrt(np.mean(pin**2))),
        pin_max=float(pin.max()),
        roller_rms=float(np.sqrt(np.mean(a[:, 5] ** 2))),
        length=float(seg_len.mean()),
        chain=chain_dL(nseg),
        wd=str(wd),
        kpin=kpin,
        solver_failed=msg.count("Failed size"),
        wild=msg.count("wild motion"),
        burn=burn_time,
        drag="4πη" if drag_4pi else "own",
        seg_err=seg_err,
        series=dL,
    )


# ---- the benchmark table ------------------------------------------------------
# (segments, dt [s], steps, frames, pin/roller stiffness [pN/um], burn-in [s],
#  drag: "own" = Cytosim's default cylinder formula, "4pi" = isotropic 4 pi eta)
CASES = [
    (40, 1e-2, 40_000, 4_000, 1e3, 2.0, "own"),
    (40, 1e-4, 200_000, 10_000, 1e3, 0.5, "own"),
    (40, 1e-5, 1_000_000, 10_000, 1e3, 0.5, "own"),
    (40, 1e-6, 5_000_000, 10_000, 1e3, 0.3, "own"),
    (400, 1e-2, 6_000, 1_000, 1e3, 2.0, "own"),
    (400, 1e-4, 40_000, 4_000, 1e3, 0.3, "own"),
    (400, 1e-5, 60_000, 3_000, 1e3, 0.15, "own"),
    # pin/roller stiffness sensitivity at the large step (40 segments)
    (40, 1e-2, 40_000, 4_000, 1e2, 2.0, "own"),
    (40, 1e-2, 40_000, 4_000, 1e4, 2.0, "own"),
    # drag raised to the project's 4 pi eta (only the time scales change)
    (40, 1e-2, 40_000, 4_000, 1e3, 2.0, "4pi"),
    (40, 1e-5, 1_000_000, 10_000, 1e3, 0.5, "4pi"),
]


def fmt_table(rows) -> str:
    cont = continuum_dL()
    out = [
        "| segments | Δt (s) | steps | pin k (pN/µm) | drag | ⟨ΔL⟩ ± SE (µm) "
        "| own chain ΔL (µm) | ⟨ΔL⟩/chain | µs per step (CPU) | µs per step (wall) "
        "| solver fails / wild-motion repairs per step | pin rms (µm) "
        "| max \\|h/h0 − 1\\| |",
        "|---:|---:|---:|---:|:---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['nseg']} | {r['dt']:g} | {r['nsteps']:,} | {r['kpin']:g} | {r['drag']} "
            f"| {r['mean']:.5f} ± {r['se']:.5f} | {r['chain']:.4f} | {r['mean'] / r['chain']:.2f} "
            f"| {r['us_cpu']:.1f} | {r['us_wall']:.1f} "
            f"| {r['solver_failed'] / r['nsteps']:.2f} / {r['wild'] / r['nsteps']:.2f} "
            f"| {r['pin_rms']:.4f} | {r['seg_err']:.1e} |"
        )
    out.append("")
    out.append(
        f"Continuum equipartition ΔL_T = kT(aL0 coth(aL0) − 1)/(4τ) = {cont:.4f} µm; "
        f"the 'own chain' column is the small-angle equilibrium of Cytosim's N-segment "
        f"chain with the same κ, τ, pin and roller (it is below ΔL_T by the modes the mesh "
        f"truncates).  Cytosim drag per length {cytosim_drag_per_length():.3e} pN s/µm² "
        f"= 4πη / {4 * math.pi * ETA / cytosim_drag_per_length():.2f} (isotropic)."
    )
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny smoke run (steps / 20)")
    ap.add_argument("--jobs", type=int, default=2, help="make -j (max 2 here)")
    ap.add_argument(
        "--install-deps", action="store_true", help="apt-get install BLAS/LAPACK if missing (root)"
    )
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, help="also write the markdown table here")
    args = ap.parse_args()
    t_start = time.time()
    fetch_sdist()
    ensure_deps(args.install_deps)
    build(min(args.jobs, 2))
    rows = []
    for nseg, dt, nsteps, nframes, k, burn, drag in CASES:
        if args.quick:
            nsteps, nframes = nsteps // 20, max(nframes // 20, 100)
            burn = min(burn, 0.2 * nsteps * dt)
        try:
            r = run_case(
                nseg,
                dt,
                nsteps,
                nframes,
                seed=args.seed,
                kpin=k,
                kroll=k,
                burn_time=burn,
                drag_4pi=(drag == "4pi"),
            )
        except Exception as exc:  # noqa: BLE001  (a failed Cytosim run is a result)
            print(
                f"run failed: {nseg} segments, dt={dt:g}, k={k:g}: "
                f"{str(exc).strip().splitlines()[-4:]}",
                flush=True,
            )
            continue
        rows.append(r)
        print(
            f"  {nseg:4d} seg  dt={dt:<7g} k={k:<6g} drag={drag:<3} "
            f"<dL>={r['mean']:.4f}±{r['se']:.4f} "
            f"(chain {r['chain']:.4f})  {r['us_cpu']:.1f} us/step CPU  "
            f"[{r['wall']:.1f} s wall, tau_int {r['tint']:.1f} frames, "
            f"{r['samples']} samples]",
            flush=True,
        )
    table = fmt_table(rows)
    print()
    print(
        f"Cytosim {VERSION} (DIM=2, one thread), seed {args.seed}, "
        f"kT={KT:.5g} pN µm, κ={KAPPA:.4g} pN µm², τ={TAU:g} pN, L0={L0:g} µm"
    )
    print()
    print(table)
    print(f"\ntotal {time.time() - t_start:.0f} s")
    if args.out:
        args.out.write_text(table + "\n")


if __name__ == "__main__":
    main()

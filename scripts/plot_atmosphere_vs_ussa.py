"""Compare the seed's 21-layer atmosphere with the US Standard Atmosphere 1976.

Writes ``docs/atmosphere_vs_ussa1976.png`` (density 0-1000 km on a log axis and
the seed/USSA ratio) and prints a Markdown table of the ratio at the reference
altitudes.  The naive gas-constant pairing (Table 1's ``R`` column with the
molecular-scale temperature) is drawn too, to show why the module avoids it.

Usage::

    python scripts/plot_atmosphere_vs_ussa.py [--out PATH] [--dpi N]

Needs the ``ussa1976`` package (a dev dependency).
"""

from __future__ import annotations

import argparse
import os
import uuid
from pathlib import Path

import numpy as np
import ussa1976
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from disturb import atmosphere as atm, atmosphere_seed

REPO = Path(__file__).resolve().parents[1]
TABLE_KM = [0, 11, 20, 50, 86, 100, 150, 200, 300, 400, 500, 600, 700]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "atmosphere_vs_ussa1976.png")
    parser.add_argument("--dpi", type=int, default=100)
    args = parser.parse_args()

    # Dense where the profile bends (the layer bases), ussa1976's own limit at 1000 km.
    h = np.unique(np.concatenate([np.linspace(0.0, 1000e3, 401), atm.LAYER_BASE_M]))
    ref = ussa1976.compute(z=h, variables=["rho"])["rho"].values
    seed = atm.standard_atmosphere(h).density
    _, _, naive = atmosphere_seed._seed_profile(h, atm.TABLE_GAS_CONSTANT)
    km = h / 1e3

    fig = Figure(figsize=(10.0, 5.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax_rho, ax_ratio = fig.subplots(1, 2, sharey=True)
    ax_rho.semilogx(ref, km, color="black", lw=2.0, label="USSA 1976 (ussa1976)")
    ax_rho.semilogx(seed, km, color="tab:blue", label="seed, consistent $R_0$ with $T_M$")
    ax_rho.semilogx(naive, km, color="tab:red", ls=":", label="seed, naive table $R$ with $T_M$")
    ax_rho.set_xlabel("density [kg/m$^3$]")
    ax_rho.set_ylabel("geometric altitude [km]")
    ax_rho.legend(loc="upper right", fontsize="small")

    ax_ratio.semilogx(seed / ref, km, color="tab:blue", label="consistent / USSA 1976")
    ax_ratio.semilogx(naive / ref, km, color="tab:red", ls=":", label="naive / USSA 1976")
    ax_ratio.axvline(1.0, color="black", lw=0.8)
    ax_ratio.set_xlim(0.8, None)
    ax_ratio.set_xlabel("density ratio to USSA 1976")
    ax_ratio.legend(loc="lower right", fontsize="small")
    for ax in (ax_rho, ax_ratio):
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylim(0.0, 1000.0)
        for base in atm.LAYER_BASE_M[7:] / 1e3:
            ax.axhline(base, color="grey", lw=0.3, alpha=0.5)
    fig.suptitle("Seed 21-layer atmosphere (USSA 1976 below 86 km, USSA 1962 above) vs USSA 1976")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.parent / f".{args.out.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp"
    try:
        with open(tmp, "xb") as fh:
            fig.savefig(fh, format="png", dpi=args.dpi)
        os.replace(tmp, args.out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise

    z = np.array(TABLE_KM, dtype=float) * 1e3
    ref_t = ussa1976.compute(z=z, variables=["rho"])["rho"].values
    seed_t = atm.standard_atmosphere(z).density
    _, _, naive_t = atmosphere_seed._seed_profile(z, atm.TABLE_GAS_CONSTANT)
    print("| h [km] | USSA 1976 [kg/m^3] | seed [kg/m^3] | seed/USSA | naive/USSA |")
    print("|---:|---:|---:|---:|---:|")
    for k, r, s, n in zip(TABLE_KM, ref_t, seed_t, naive_t):
        print(f"| {k} | {r:.4e} | {s:.4e} | {s / r:.4f} | {n / r:.3f} |")
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} kB)")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Plot eta = q/p and the volumetric strain against the axial strain of one test's shearing stage.

usage: plot_triaxial.py RESULTS_H5 OUT_PNG
Reads the time series written by dem_triaxial (/timeseries/<column>, SI units, strains as fractions).
"""
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from demtools.readers import SHEAR_STAGE, as_str, read_status, timeseries  # noqa: E402


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    c = timeseries(argv[1], stage=SHEAR_STAGE)
    if not len(c.get("stage", ())):
        sys.stderr.write(f"{argv[1]}: no shearing rows (status: {read_status(argv[1], None)})\n")
        return 1
    e1, ev, eta, b = 100 * c["eps1"], 100 * c["epsv"], c["eta"], c["b_measured"]
    with h5py.File(argv[1], "r") as f:
        cfg = as_str(f.attrs["config_non_defaults"])
    fig, ax = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    ax[0].plot(e1, eta, "k-")
    ax[0].set_ylabel(r"stress ratio $\eta = q/p$ [-]")
    ax[0].grid(alpha=0.3)
    ax[0].set_title(f"true triaxial test, b = {np.median(b[len(b)//10:]):.2f} (measured)", fontsize=10)
    ax[1].plot(e1, ev, "b-")
    ax[1].set_ylabel(r"volumetric strain $\varepsilon_v$ [%] (compression +)")
    ax[1].set_xlabel(r"axial strain $\varepsilon_1$ [%]")
    ax[1].grid(alpha=0.3)
    fig.text(0.01, 0.005, cfg.replace("\n", "; ")[:180], fontsize=6)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=120)
    print(f"wrote {argv[2]}: {len(e1)} rows, peak eta {eta.max():.3f} at eps1 {e1[eta.argmax()]:.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

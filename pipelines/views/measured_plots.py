"""Plot of a registered measured disk: the form deviation of every tooth along its profile."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_form_deviation(registration, path, title: str = "") -> Path:
    """One line per tooth: residual normal deviation (µm, + more material) against point index
    along the tooth, with its peak-to-valley and RMS in the legend; the fitted D_A and pitch in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.0, 4.0), gridspec_kw={"width_ratios": [3, 1]})
    for k, r in enumerate(registration.residual_mm):
        along = np.linspace(0.0, 1.0, len(r))
        ax.plot(along, r * 1e3, lw=0.8, label=f"tooth {k + 1}: {registration.form_pv_um[k]:.2f} p-p, "
                f"{registration.form_rms_um[k]:.2f} RMS")
    ax.set_xlabel("position along the tooth (valley to valley)")
    ax.set_ylabel("form deviation, µm")
    ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    teeth = np.arange(1, len(registration.pitch_deviation_mm) + 1)
    bx.bar(teeth, registration.pitch_deviation_mm * 1e3)
    bx.set_xlabel("tooth")
    bx.set_ylabel("pitch deviation, µm")
    bx.grid(alpha=0.3)
    fig.suptitle(title or f"D_A = {registration.D_A_mm * 1e3:.2f} µm, Fp = {registration.Fp_mm * 1e3:.2f} µm",
                 fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

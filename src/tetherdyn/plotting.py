"""Figures from results files only: plotting never re-runs physics."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr


def plot_summary(ds: xr.Dataset, path: str | Path) -> Path:
    """The standard panel set of a run: length, libration, u - u_e, v at the probe, tension, H_hat."""
    t_h = ds["time"].values / 3600.0
    panels = [
        ("length", 1e-3, "deployed length l [km]"),
        ("libration", 180.0 / np.pi, "libration Θ [deg]"),
        ("elastic_u_subsatellite", 1.0, "u − u_e at subsatellite [m]"),
        (
            "elastic_v_probe",
            1.0,
            f"v at {ds.attrs.get('param.output.probe_distance', 5000) / 1e3:g} km from subsatellite [m]",
        ),
        ("tension_reelout", 1.0, "tension at reel-out point [N]"),
        ("modified_hamiltonian", 1.0, "Ĥ − Ĥ_e(l) (dimensionless)"),
    ]
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True, constrained_layout=True)
    for ax, (name, scale, label) in zip(axes.flat, panels, strict=True):
        y = ds[name].values * scale
        if name == "modified_hamiltonian":
            y = y - ds["equilibrium_hamiltonian"].values
        ax.plot(t_h, y, lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [h]")
    fig.suptitle(ds.attrs.get("title", "tetherdyn run"))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

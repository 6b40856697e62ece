"""Figuring's files: figuring.png, dwell.csv, residual.csv, tables.

Tables are CSV or Parquet (`process.tables.write_table`, re-exported here); the report's
report.json's `figuring`. Each writes one file at the path it is given (the job writes into
its staging folder, which is renamed into place: `process.staged_output`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from process.figuring.dwell_solver import DwellSolution
from process.figuring.prediction import FiguringPrediction
from process.tables import CSV_MAX_ROWS, write_csv_columns, write_table

__all__ = [
    "CSV_MAX_ROWS",
    "plot_figuring",
    "write_dwell_csv",
    "write_residual_csv",
    "write_table",
]


def write_dwell_csv(path: str | Path, solution: DwellSolution) -> None:
    """u_m, v_m, dwell_s_per_m2 at the dwell region's nodes."""
    u, v = np.meshgrid(solution.u_m, solution.v_m, indexing="ij")
    region = solution.region
    write_csv_columns(
        path,
        ("u_m", "v_m", "dwell_s_per_m2"),
        [u[region], v[region], solution.dwell_s_per_m2[region]],
        ("%.4f", "%.4f", "%.6e"),
    )


def write_residual_csv(path: str | Path, prediction: FiguringPrediction) -> None:
    """u_m, v_m, initial_m, removal_m, residual_m inside the clear aperture."""
    u, v = np.meshgrid(prediction.u_m, prediction.v_m, indexing="ij")
    inside = prediction.aperture
    write_csv_columns(
        path,
        ("u_m", "v_m", "initial_m", "removal_m", "residual_m"),
        [
            u[inside],
            v[inside],
            prediction.initial_m[inside],
            prediction.removal_m[inside],
            prediction.residual_m[inside],
        ],
        ("%.4f", "%.4f", "%.6e", "%.6e", "%.6e"),
    )


def _stats_title(name: str, values: np.ndarray) -> str:
    rms = float(np.sqrt(np.mean((values - values.mean()) ** 2)))
    return f"{name}\nPV {np.ptp(values) * 1e9:.1f} nm, RMS {rms * 1e9:.2f} nm"


def plot_figuring(
    path: str | Path,
    prediction: FiguringPrediction,
    solution: DwellSolution,
    *,
    title: str,
) -> None:
    """Measured error, dwell map, predicted residual side by side; one scale for both maps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u, v = prediction.u_m * 1e3, prediction.v_m * 1e3
    extent = (u[0], u[-1], v[0], v[-1])
    initial = prediction.initial_m[prediction.aperture]
    residual = prediction.residual_m[prediction.aperture]
    centred = prediction.initial_m - initial.mean()
    limit = 1e9 * float(np.max(np.abs(initial - initial.mean())))
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2), dpi=100)
    shown = [
        (1e9 * centred, "measured error (terms removed)", "height [nm]", "RdBu_r"),
        (
            np.where(solution.region, solution.dwell_s_per_m2, np.nan) / 3600.0,
            f"dwell map, {solution.process_time_s / 3600:.2f} h",
            "dwell [h/m^2]",
            "viridis",
        ),
        (1e9 * prediction.residual_m, "predicted residual", "height [nm]", "RdBu_r"),
    ]
    for ax, (image, name, label, cmap) in zip(axes, shown, strict=True):
        scale = {"vmin": -limit, "vmax": limit} if cmap == "RdBu_r" else {}
        drawn = ax.imshow(image.T, origin="lower", extent=extent, cmap=cmap, **scale)
        ax.set_xlabel("u [mm]")
        ax.set_ylabel("v [mm]")
        fig.colorbar(drawn, ax=ax, label=label, shrink=0.8)
        ax.set_title(name, fontsize=10)
    axes[0].set_title(_stats_title("measured error (terms removed)", initial), fontsize=10)
    axes[2].set_title(_stats_title("predicted residual", residual), fontsize=10)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.05, right=0.97, top=0.84, bottom=0.1, wspace=0.35)
    fig.savefig(path)
    plt.close(fig)

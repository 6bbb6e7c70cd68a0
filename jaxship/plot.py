"""Matplotlib figures for trajectories. Uses the Agg backend; returns the figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def overview(traj, title="", path=None, L=None):
    """Track (east vs north) beside time histories of rudder, heading, yaw rate, roll and speed."""
    c = traj.columns()
    deg = np.degrees
    fig = plt.figure(figsize=(13, 7.5), constrained_layout=True)
    gs = fig.add_gridspec(5, 2, width_ratios=[1.1, 1.4])
    ax = fig.add_subplot(gs[:, 0])
    ax.plot(c["y"], c["x"], lw=1.6)
    ax.plot(c["y"][0], c["x"][0], "go", label="start")
    ax.set_xlabel("y, east [m]")
    ax.set_ylabel("x, north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("track")
    rows = [
        ("rudder [deg]", [(deg(c["delta"]), "delta"), (deg(c["delta_c"]), "delta_c")]),
        ("heading psi [deg]", [(deg(c["psi"]), "psi")]),
        ("yaw rate r [deg/s]", [(deg(c["r"]), "r")]),
        ("roll phi [deg]", [(deg(c["phi"]), "phi")]),
        ("speed U [m/s]", [(np.hypot(c["u"], c["v"]), "U")]),
    ]
    for i, (label, series) in enumerate(rows):
        a = fig.add_subplot(gs[i, 1])
        for y, name in series:
            a.plot(c["t"], y, lw=1.2, label=name, ls="--" if name.endswith("_c") else "-")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        if len(series) > 1:
            a.legend(loc="upper right", fontsize=8)
        if i < len(rows) - 1:
            a.tick_params(labelbottom=False)
    a.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    if path:
        fig.savefig(path, dpi=120)
    return fig

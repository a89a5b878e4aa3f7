"""Sections of the vortex snapshots for the compare report: Q criterion and pressure in the plane normal
to the wing's span at one spanwise station (the view of the spec's leading-edge-vortex figures).

The plane moves with the stroke but not with the pitch: at time t its axes are the columns 0 and 1 of
``Rz(-beta) Ry(phi)`` (the stroke direction and the stroke-plane normal), through the point at radius
``station * (R + l)`` along the span, so the plate's chord shows at its pitch angle.  Fields come from the
``vortex_NNNN.h5`` snapshots (cell-centred Q and p, in c_mean and U units, arrays stored z, y, x for
XDMF) by trilinear interpolation on the stretched grid.
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
from scipy.interpolate import RegularGridInterpolator

from ..kinematics import rot_y

STATION = 0.6              # spanwise station, fraction of the tip radius R + l from the shoulder
HALF_WIDTH = (2.5, 2.0)    # plane extent, c_mean: +-a along the stroke, +-b along the stroke-plane normal
SAMPLES = (251, 201)
Q_LEVELS = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)   # Q in (U / c_mean)^2


def snapshot_paths(run_dir) -> list[Path]:
    return sorted(Path(run_dir).glob("vortex_[0-9][0-9][0-9][0-9].h5"))


def _read(path):
    with h5py.File(path, "r", locking=False) as f:
        faces = [f[f"grid/{a}_faces"][...] for a in "xyz"]
        fields = {k: np.transpose(f[f"cell/{k}"][...]) for k in ("Q", "p")}   # -> (x, y, z)
        return faces, fields, float(f.attrs["t"]), float(f.attrs.get("t_over_T", np.nan))


def section(setup, path, station: float = STATION):
    """Q, p on the section plane of one snapshot, the plane's coordinates and the plate's chord line."""
    faces, fields, t, t_over_T = _read(path)
    centres = [0.5 * (c[1:] + c[:-1]) for c in faces]
    kin = setup.kinematics_cfd
    angles = kin.dimensional.sample(t * kin.time_unit)
    frame = kin.dimensional.stroke_to_inertial() @ rot_y(float(angles.phi))   # no pitch
    Q_wing, x0 = kin.pose(t)
    r = station * setup.wing_cfd.tip_radius
    origin = x0 + Q_wing @ np.array([0.0, 0.0, r])            # the span axis is the same with or without pitch
    a = np.linspace(-HALF_WIDTH[0], HALF_WIDTH[0], SAMPLES[0])
    b = np.linspace(-HALF_WIDTH[1], HALF_WIDTH[1], SAMPLES[1])
    A, B = np.meshgrid(a, b, indexing="xy")
    pts = origin + A[..., None] * frame[:, 0] + B[..., None] * frame[:, 1]
    out = {}
    for name, values in fields.items():
        interp = RegularGridInterpolator(centres, values, bounds_error=False, fill_value=np.nan)
        out[name] = interp(pts.reshape(-1, 3)).reshape(A.shape)
    wing = setup.wing_cfd
    le = float(wing.leading_edge(np.array([r]))[0])
    chord = np.array([[0.0, le, r], [0.0, le - float(wing.chord(np.array([r]))[0]), r]])
    ends = x0 + chord @ Q_wing.T - origin
    line = np.stack([ends @ frame[:, 0], ends @ frame[:, 1]], axis=1)
    return {"a": a, "b": b, "Q": out["Q"], "p": out["p"], "chord": line, "t": t, "t_over_T": t_over_T,
            "phi_deg": float(np.degrees(angles.phi)), "eta_deg": float(np.degrees(angles.eta)), "radius": r}


def write_vortex_figure(path, setup, run_dir, station: float = STATION) -> list[dict]:
    """One row per snapshot: Q > 0 and the pressure on the section; returns the rows' metadata."""
    import matplotlib.pyplot as plt

    snaps = snapshot_paths(run_dir)
    if not snaps:
        return []
    rows = [section(setup, p, station) for p in snaps]
    fig, axes = plt.subplots(len(rows), 2, figsize=(9.0, 3.0 * len(rows)), squeeze=False)
    for (axq, axp), s in zip(axes, rows):
        q = np.where(np.isfinite(s["Q"]), s["Q"], 0.0)
        cq = axq.contourf(s["a"], s["b"], q, levels=list(Q_LEVELS), cmap="Greys", extend="max")
        p = s["p"]
        lim = float(np.nanpercentile(np.abs(p), 99.0)) or 1.0
        cp = axp.pcolormesh(s["a"], s["b"], p, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
        for ax in (axq, axp):
            ax.plot(s["chord"][:, 0], s["chord"][:, 1], "-", color="tab:orange", lw=2.5)
            ax.plot(s["chord"][0, 0], s["chord"][0, 1], "o", color="tab:orange", ms=4)   # leading edge
            ax.set_aspect("equal")
            ax.set_xlabel("along the stroke [c_mean]", fontsize=8)
            ax.set_ylabel("stroke-plane normal [c_mean]", fontsize=8)
            ax.tick_params(labelsize=7)
        head = (f"t/T = {s['t_over_T']:.2f}, phi = {s['phi_deg']:.0f} deg, eta = {s['eta_deg']:.0f} deg, "
                f"r = {station:g} (R + l)")
        axq.set_title("Q (U/c)^2, " + head, fontsize=8)
        axp.set_title("p / (rho U^2), " + head, fontsize=8)
        fig.colorbar(cq, ax=axq, shrink=0.8)
        fig.colorbar(cp, ax=axp, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [{k: s[k] for k in ("t", "t_over_T", "phi_deg", "eta_deg", "radius")} for s in rows]

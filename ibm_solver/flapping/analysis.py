"""Post-processing of a flapping run against the quasi-steady model (used by ``ibm-solver compare``).

All CFD quantities are in CFD units (c_mean, U, rho = 1); model quantities are converted to the same
coefficients (one wing, C_F = 2F/(rho U^2 S), C_P = 2P/(rho U^3 S)) with the model's own U, which is
the CFD's (``flapping.setup``).  Phases are t/T within a period, CFD step records placed at mid-step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
import logging
from pathlib import Path

import h5py
import numpy as np

from ..casefile.loader import load_case
from ..casefile.model import load_model_sections
from ..errors import CaseError
from ..quasisteady.analysis import analyse, build_model, evaluate_case, sectional_means
from .coefficients import sectional_coefficients
from ..observers.body_forces import FORCES_NAME, read_body_forces, strip_column
from .recorder import STRIP_QUANTITIES, period_means
from .observers import DOWNWASH_NAME, pair_values
from .setup import flapping_setup

logger = logging.getLogger(__name__)

TABLE_4_1 = {"F_Y_pair_mN": 56.8, "P_aero_pair_mW": 470.4, "eta_aero": 0.207}   # Part I, case 1, grid III
SPEC_MEAN_DIFFERENCES = {"lift": 0.5, "drag": 4.1, "power": 10.8}                # Part I Chapter 6, percent
PERIODS_IN_SPEC = 5
BEETLE_WING_LENGTH_M = 0.0512   # R of the beetle of Part I (cases/beetle_*.toml)


def is_beetle(case) -> bool:
    """Whether ``case`` is the beetle of Part I (its measured motion family, ``berman_wang``, on its R = 51.2 mm
    wing): the only case that Table 4.1, PERIODS_IN_SPEC and the spec's grid-III statements are about."""
    cfg = case["kinematics"]
    return cfg.kinematics.kind == "berman_wang" and abs(cfg.wing.length - BEETLE_WING_LENGTH_M) < 1e-9


@dataclass
class RunData:
    """A run directory's outputs: summary (dict), forces (column -> array), downwash planes."""

    directory: Path
    summary: dict
    forces: dict
    case: object
    setup: object
    downwash: dict = field(default_factory=dict)   # period index -> (x, z, mean v [i, k]); "y_plane"

    @property
    def period(self) -> float:
        return self.setup.period

    @property
    def complete_periods(self) -> list[int]:
        return [p["index"] for p in self.period_summaries()]

    def period_summaries(self) -> list[dict]:
        """Period means recomputed from forces.h5 (the same function the run uses)."""
        f = self.forces
        if "t" not in f or f["t"].size == 0:
            return []
        keys = ("C_L", "C_D", "C_FY", "C_P")
        return period_means(f["t"], f["dt"], {k: f[k] for k in keys}, self.period)

    def window(self, index: int) -> np.ndarray:
        """Boolean mask of the forces rows whose mid-step time lies in period ``index`` (1-based)."""
        tm = self.forces["t"] - 0.5 * self.forces["dt"]
        return (tm >= (index - 1) * self.period) & (tm < index * self.period)

    def phase(self, index: int) -> np.ndarray:
        sel = self.window(index)
        return (self.forces["t"][sel] - 0.5 * self.forces["dt"][sel]) / self.period - (index - 1)


def find_case_file(run_dir: Path, summary: dict, case_path=None) -> Path:
    if case_path is not None:
        return Path(case_path)
    for candidate in (run_dir / "case.toml", Path(summary.get("case_source", ""))):
        if candidate.is_file():
            return candidate
    raise CaseError("--case", f"cannot find the case file of {run_dir} (tried case.toml and "
                              f"summary.json case_source = {summary.get('case_source')!r}); pass --case")


def check_same_run(run_dir: Path, summary: dict, case) -> None:
    """CaseError unless summary.json, the record files and the case all come from one case (their
    fingerprints agree): a directory holding the outputs of two runs is refused."""
    prints = {"the case file": case.fingerprint}
    if summary.get("fingerprint"):
        prints["summary.json"] = summary["fingerprint"]
    for name in (FORCES_NAME, "timeseries.h5"):
        path = run_dir / name
        if path.exists():
            try:
                with h5py.File(path, "r", locking=False) as f:
                    if "fingerprint" in f.attrs:
                        prints[name] = str(f.attrs["fingerprint"])
            except OSError as e:
                raise CaseError(str(path), f"cannot read it as HDF5 ({e}); allowed: the file a run wrote") from None
    if len(set(prints.values())) > 1:
        listed = ", ".join(f"{k} {v[:12]}" for k, v in prints.items())
        raise CaseError(str(run_dir), f"holds outputs of different cases (fingerprints: {listed}); allowed: the "
                                      f"directory of one run (rerun with --overwrite, or pass --case)")


def load_run(run_dir, case_path=None) -> RunData:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise CaseError(str(run_dir), "run directory not found")
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except FileNotFoundError:
        summary = {}
    case = load_case(find_case_file(run_dir, summary, case_path))
    setup = flapping_setup(case)
    forces = {}
    path = run_dir / FORCES_NAME
    if not path.exists():
        raise CaseError(str(run_dir), f"no {FORCES_NAME}: not a flapping run directory (or nothing written yet)")
    check_same_run(run_dir, summary, case)
    try:
        forces = read_body_forces(path, setup.body_name)
    except KeyError as e:
        raise CaseError(str(path), str(e.args[0])) from None
    except OSError as e:
        raise CaseError(str(path), f"cannot read it as HDF5 ({e}); allowed: the file a run wrote") from None
    ok = np.isfinite(forces.get("C_L", np.zeros(0)))
    forces = {k: v[ok] for k, v in forces.items()}
    downwash = {}
    dpath = run_dir / DOWNWASH_NAME
    if dpath.exists():
        with h5py.File(dpath, "r") as f:
            downwash["y_plane"] = float(f.attrs["y_plane"])
            for name in f:
                if name.startswith("period_"):
                    downwash[int(name.split("_")[1])] = (f["x"][...], f["z"][...], f[name][...],
                                                         float(f[name].attrs.get("coverage", 1.0)))
    return RunData(run_dir, summary, forces, case, setup, downwash)


# ----------------------------------------------------------------------------------------- model
@dataclass
class ModelCurves:
    """One model evaluation as coefficients over one period: phase s, C_L, C_D, C_P (n_t,), means,
    the downwash w(z) / U on the model strips (or None) and sectional means."""

    label: str
    s: np.ndarray
    C_L: np.ndarray
    C_D: np.ndarray
    C_P: np.ndarray
    C_FY: np.ndarray
    means: dict
    z_hat: np.ndarray
    w_over_U: np.ndarray | None
    sectional: dict
    pair: dict
    plate_frame: dict = field(default_factory=dict)   # C_N, C_T, C_P_sweep, C_P_pitch (n_t,)


def model_curves(case, downwash: str, k: float = 0.0, coefficients: str | None = None, label: str = "") -> ModelCurves:
    cfg = load_model_sections(case.raw)
    model = build_model(cfg, coefficients=coefficients)
    result, info = evaluate_case(model, downwash, k)
    summ = analyse(result)
    sc = summ.scales
    fu, pu = sc.force_unit, sc.power_unit
    s = (model.t - model.t[0]) / model.period
    w = info.get("w")
    if w is not None:
        w = np.asarray(w)
        w = (w.mean(axis=0) if w.ndim == 2 else w) / sc.U
    d = summ.as_dict()
    means = {"C_L": d["single_wing"]["C_L"], "C_D": d["single_wing"]["C_D"], "C_FY": d["single_wing"]["C_FY"],
             "C_P": d["single_wing"]["C_P_aero"]}
    pair = {"F_Y_pair_mN": d["pair"]["F_Y_mN"], "P_aero_pair_mW": d["pair"]["P_aero_mW"], "eta_aero": d["eta_aero"]}
    f, tq, om = result.force(), result.torque(), model.omega
    plate = {"C_N": f[:, 0] / fu, "C_T": -f[:, 1] / fu,
             "C_P_sweep": (tq[:, 0] * om[:, 0] + tq[:, 1] * om[:, 1]) / pu, "C_P_pitch": tq[:, 2] * om[:, 2] / pu}
    return ModelCurves(label, s, result.lift() / fu, result.drag() / fu, result.power() / pu,
                       result.vertical_force() / fu, means, model.z / model.wing.tip_radius, w,
                       sectional_means(result), pair, plate)


def standard_models(case) -> dict[str, ModelCurves]:
    """The model variants of the spec's comparisons: w = 0, steady w(z) (5.33), sawtooth k = 1, baseline."""
    return {"w0": model_curves(case, "none", label="model, w = 0"),
            "steady": model_curves(case, "steady", label="model, steady w(z)"),
            "sawtooth": model_curves(case, "sawtooth", 1.0, label="model, sawtooth k = 1"),
            "baseline": model_curves(case, "none", coefficients="wang2016", label="Wang et al. (2016) baseline")}


# ----------------------------------------------------------------------------------------- CFD
def cfd_sectional(run: RunData, index: int) -> dict | None:
    """Time-averaged sectional C_l, C_d, C_p of period ``index`` from the strip columns (None: no strips)."""
    n = int(run.summary.get("reference", {}).get("strips", 0)) or _count_strips(run.forces)
    if n == 0:
        return None
    sel = run.window(index)
    if not sel.any():
        return None
    w = run.forces["dt"][sel]
    means = {q: np.array([np.dot(w, run.forces[strip_column(i, q)][sel]) / w.sum() for i in range(n)])
             for q in STRIP_QUANTITIES}
    wing = run.setup.wing_cfd
    z0, z1 = wing.span_range
    dz = (z1 - z0) / n
    z = z0 + (np.arange(n) + 0.5) * dz
    kin = run.setup.kinematics_cfd
    ts = (index - 1) * run.period + (np.arange(720) + 0.5) * run.period / 720
    dphi = kin.dimensional.sample(ts * kin.time_unit).dphi * kin.time_unit
    out = sectional_coefficients(means["L"][None], means["D"][None], means["P"][None], z, dz, wing.chord(z), dphi)
    out["z_hat"] = z / wing.tip_radius
    return out


def _count_strips(forces) -> int:
    n = 0
    while strip_column(n, "L") in forces:
        n += 1
    return n


def cfd_downwash_profile(run: RunData, index: int, n_bins: int = 24):
    """(z_hat, w/U, coverage): -v averaged over the plane's swept sector, in annuli of radius r about the
    shoulder (r = sqrt(X^2 + Z^2)), for period ``index``.  The sector is the sweep range
    phi_0 +- phi_m of azimuth atan2(X, Z).  None if the period's plane is missing."""
    if index not in run.downwash:
        return None
    x, z, v, coverage = run.downwash[index]
    X, Z = np.meshgrid(x, z, indexing="ij")
    dxa = np.gradient(x)[:, None] * np.gradient(z)[None, :]
    r = np.hypot(X, Z)
    az = np.arctan2(X, Z)
    a = run.setup.kinematics.angles
    phi_lo = getattr(a, "phi_0", 0.0) - 0.5 * a.stroke_amplitude
    phi_hi = getattr(a, "phi_0", 0.0) + 0.5 * a.stroke_amplitude
    wing = run.setup.wing_cfd
    edges = np.linspace(0.0, wing.tip_radius, n_bins + 1)
    inside = (az >= phi_lo) & (az <= phi_hi)
    prof = np.full(n_bins, np.nan)
    for b in range(n_bins):
        m = inside & (r >= edges[b]) & (r < edges[b + 1])
        if m.any():
            prof[b] = -np.sum(v[m] * dxa[m]) / np.sum(dxa[m])
    return 0.5 * (edges[1:] + edges[:-1]) / wing.tip_radius, prof, coverage


def mean_differences(cfd: dict, model: ModelCurves) -> dict:
    """(model - CFD) / |CFD| in percent for the mean lift, drag and power coefficients."""
    out = {}
    for name, key in (("lift", "C_L"), ("drag", "C_D"), ("power", "C_P")):
        c = cfd[key]
        out[name] = 100.0 * (model.means[key] - c) / abs(c) if c != 0 else float("nan")
    return out


PLATE_FRAME_KEYS = ("C_N", "C_T", "C_L", "C_D", "C_P", "C_P_sweep", "C_P_pitch")
PHASE_WINDOWS = (("first half-stroke", 0.0, 0.5), ("mid-stroke 1", 0.15, 0.35),
                 ("second half-stroke", 0.5, 1.0), ("mid-stroke 2", 0.65, 0.85))


def plate_frame_windows(run: RunData, index: int, model: ModelCurves) -> list[dict] | None:
    """Time means of the plate-frame force (C_N normal, C_T chordwise towards the trailing edge), the
    lift, drag and power with its sweep and pitch parts over the half-strokes and mid-stroke windows
    (t/T within period ``index``) of the CFD, beside the model's over the same phases (None: the run's
    forces.h5 has no plate-frame columns); ``lines_chordwise_share``: the sheet's line-pressure chordwise
    force left out of the record (forces.h5 C_T_lines, where present) over the CFD's C_N."""
    f = run.forces
    if "C_N" not in f:
        return None
    sel = run.window(index)
    s = run.phase(index)
    dt = f["dt"][sel]
    rows = []
    for name, lo, hi in PHASE_WINDOWS:
        m = (s >= lo) & (s < hi)
        mm = (model.s >= lo) & (model.s < hi)
        if not m.any():
            continue
        cfd = {k: float(np.dot(dt[m], f[k][sel][m]) / dt[m].sum()) for k in PLATE_FRAME_KEYS}
        mod = {k: float(np.mean((model.plate_frame[k] if k in model.plate_frame else getattr(model, k))[mm]))
               for k in PLATE_FRAME_KEYS}
        row = {"window": name, "t_over_T": [lo, hi], "cfd": cfd, "model": mod,
               "cfd_chordwise_share": cfd["C_T"] / cfd["C_N"], "model_chordwise_share": mod["C_T"] / mod["C_N"]}
        if "C_T_lines" in f:
            row["lines_chordwise_share"] = float(np.dot(dt[m], f["C_T_lines"][sel][m]) / dt[m].sum()) / cfd["C_N"]
        rows.append(row)
    return rows


def table_4_1_differences(values: dict) -> dict:
    """Percent difference of pair values against Part I Table 4.1 (case 1)."""
    return {k: 100.0 * (values[k] - ref) / ref for k, ref in TABLE_4_1.items()}


def cfd_period_values(run: RunData, index: int) -> dict | None:
    for p in run.period_summaries():
        if p["index"] == index:
            out = dict(p)
            out.update(pair_values(run.setup, p["C_FY"], p["C_P"]))
            return out
    return None

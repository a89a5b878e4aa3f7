"""Every shipped case runs from ``ibm-solver run`` (shortened to two steps), and every body acts on the flow.

The shortened copy of a case differs from the shipped file only in [time] (two steps) and, for a grid above
``MAX_TEST_CELLS`` (the paper's 67-million-cell grid), a fine-box spacing multiplied until it fits.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
import re
import tomllib

import pytest

from ibm_solver.casefile.loader import load_case
from ibm_solver.cli import main
from ibm_solver.observers.body_forces import read_body_forces

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.toml"))
MAX_TEST_CELLS = 2_500_000


def shortened(text: str, steps: int = 2) -> str:
    """The case text with [time] ending after ``steps`` steps (end_time and steps lines replaced)."""
    lines, out, in_time = text.splitlines(), [], False
    for line in lines:
        header = re.match(r"^\s*\[([^\]]+)\]\s*(#.*)?$", line)
        if header:
            in_time = header.group(1).strip() == "time"
            out.append(line)
            if in_time:
                out.append(f"steps = {steps}")
            continue
        if in_time and re.match(r"^\s*(end_time|steps)\s*=", line):
            continue
        out.append(line)
    return "\n".join(out) + "\n"


def coarsened(text: str, factor: float) -> str:
    """Every ``delta = x`` of [grid] multiplied by ``factor``."""
    return re.sub(r"delta = ([0-9.eE+-]+)", lambda m: f"delta = {float(m.group(1)) * factor:g}", text)


def cells_of(path: Path) -> int:
    from ibm_solver.assembly import build_grid
    return build_grid(load_case(path)["grid"]).cells


def write_short_case(src: Path, tmp_path: Path) -> Path:
    text = shortened(src.read_text())
    path = tmp_path / src.name
    path.write_text(text)
    try:
        cells = cells_of(path)
    except Exception:   # refused for memory on this machine: coarsen below
        cells = math.inf
    factor = 1.0
    while cells > MAX_TEST_CELLS:
        factor *= 2.0
        path.write_text(coarsened(text, factor))
        cells = cells_of(path)
    return path


@pytest.mark.parametrize("src", CASES, ids=[p.stem for p in CASES])
def test_every_shipped_case_runs_from_the_cli(src, tmp_path, capsys):
    out = tmp_path / "run"
    if "grid" not in tomllib.loads(src.read_text()):
        path = src
    else:
        path = write_short_case(src, tmp_path)
    case = load_case(path)
    code = main(["-q", "run", str(path), "--out", str(out), "--progress", "none"])
    if not case.is_flow_run:   # a model-only case (beetle_qs): refused with the key and exit 2
        assert code == 2 and "grid" in capsys.readouterr().err
        return
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["final_step"] == 2
    if "bodies" in case:
        for body in case["bodies"]["body"]:
            forces = read_body_forces(out / "forces.h5", body["name"])
            assert forces["t"].size == 2 and math.isfinite(float(forces["Fx"][-1]))


def cylinder_case(tmp_path: Path, name: str, body: bool = True, centre=None) -> Path:
    text = (ROOT / "cases" / "cylinder_re40.toml").read_text().replace("end_time = 60.0", "end_time = 3.0")
    assert "end_time = 3.0" in text
    if not body:
        text = text[:text.index("[bodies]")]
    if centre is not None:
        text = text.replace("radius = 0.5", f"radius = 0.5\ncentre = {list(centre)}")
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_cylinder_case_has_drag_and_differs_from_the_empty_channel(tmp_path):
    with_body, without = tmp_path / "body", tmp_path / "nobody"
    assert main(["-q", "run", str(cylinder_case(tmp_path, "c")), "--out", str(with_body), "--progress", "none"]) == 0
    assert main(["-q", "run", str(cylinder_case(tmp_path, "e", body=False)), "--out", str(without),
                 "--progress", "none"]) == 0
    forces = read_body_forces(with_body / "forces.h5", "cylinder")
    assert forces["t"][-1] == pytest.approx(3.0)
    # the impulsive start's drag is large; by t = 3 it is still above the steady C_D ~ 1.5
    assert 1.3 < forces["C_Fx"][-1] < 3.0
    assert abs(forces["C_Fy"][-1]) < 1e-6 * forces["C_Fx"][-1] + 1e-8   # symmetric: no lift
    a, b = (json.loads((d / "summary.json").read_text()) for d in (with_body, without))
    assert a["kinetic_energy"] != pytest.approx(b["kinetic_energy"], rel=1e-3)
    assert not (without / "forces.h5").exists()


@pytest.mark.parametrize("centre", [(100.0, 0.0, 0.0), (29.8, 0.0, 0.0), (0.0, -14.8, 0.0)])
def test_cylinder_outside_or_across_the_domain_is_refused(tmp_path, capsys, centre):
    out = tmp_path / "out"
    code = main(["run", str(cylinder_case(tmp_path, "far", centre=centre)), "--out", str(out), "--progress", "none"])
    err = capsys.readouterr().err
    assert code == 2 and "bodies.cylinder.centre" in err and "Traceback" not in err


def test_moving_body_leaving_the_domain_is_refused(tmp_path, capsys):
    text = (ROOT / "cases" / "cylinder_re40.toml").read_text().replace("end_time = 60.0", "end_time = 20.0")
    text = text.replace("radius = 0.5", 'radius = 0.5\nmotion = "constant_velocity"\nvelocity = [-1.0, 0.0, 0.0]')
    path = tmp_path / "moving.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--progress", "none"])
    err = capsys.readouterr().err
    assert code == 2 and "bodies.cylinder.motion" in err and "t = " in err

"""Wing geometry: the beta planform, its moments against closed forms and direct quadrature,
the inertia tensor, the table planform, and bad input."""
import math

import numpy as np
import pytest
from scipy import special

from ibm_solver.errors import CaseError
from ibm_solver.wing import (BetaPlanform, R1_MAX, TablePlanform, Wing, beta_shape_parameters,
                             ellington_r2)
from ibm_solver.casefile.model import load_model_sections

BEETLE = dict(length=0.0512, aspect_ratio=3.30)


def beetle_wing(offset_over_cmean=0.3, planform=None):
    c_mean = BEETLE["length"] / BEETLE["aspect_ratio"]
    return Wing(BEETLE["length"], BEETLE["aspect_ratio"], planform or BetaPlanform(0.44, 0.03, 0.36),
                root_offset=offset_over_cmean * c_mean, thickness=0.06 * c_mean, mass=60e-6)


def test_readme_check_values():
    # validation/reference/README.md, correction 3: r1 = 0.5 gives r2 = 0.5593 and p = q ~ 1.49
    p, q = beta_shape_parameters(0.5)
    assert ellington_r2(0.5) == pytest.approx(0.5593, abs=5e-5)
    assert p == pytest.approx(q, rel=1e-12)
    assert p == pytest.approx(1.49, abs=5e-3)


@pytest.mark.parametrize("r1", [0.4, 0.44, 0.5, 0.6])
def test_moments_without_offset_match_beta_function_closed_forms(r1):
    wing = beetle_wing(0.0, BetaPlanform(r1, 0.1, 0.4))
    p, q = beta_shape_parameters(r1)
    m = wing.moments(offset=False)
    exact = [(special.beta(p + k, q) / special.beta(p, q)) ** (1.0 / k) for k in (1, 2, 3)]
    assert [m.z1, m.z2, m.z3] == pytest.approx(exact, rel=1e-9)
    # by construction of the planform, z1 = r1 and z2 = 0.929 r1^0.732
    assert m.z1 == pytest.approx(r1, rel=1e-9)
    assert m.z2 == pytest.approx(ellington_r2(r1), rel=1e-9)
    assert m.lam == 1.0


def test_moments_with_offset_match_binomial_closed_form():
    wing = beetle_wing(0.3)
    p, q = beta_shape_parameters(0.44)
    lo = wing.root_offset / wing.length
    lam = 1.0 / (1.0 + lo)
    m = wing.moments(offset=True)
    assert m.lam == pytest.approx(wing.length / (wing.length + wing.root_offset), rel=1e-14)
    for k, zk in ((1, m.z1), (2, m.z2), (3, m.z3)):
        s = sum(math.comb(k, j) * lo ** (k - j) * special.beta(p + j, q) / special.beta(p, q) for j in range(k + 1))
        assert zk ** k == pytest.approx(s * lam ** k, rel=1e-9)


def test_kappas_and_area_match_direct_quadrature_of_the_chord():
    wing = beetle_wing(0.3)
    m = wing.moments()
    z0, z1 = wing.span_range
    n = 400000
    z = z0 + (np.arange(n) + 0.5) * (z1 - z0) / n
    dzh = (z1 - z0) / n / wing.tip_radius
    ch = wing.chord(z) / wing.c_mean
    zh = z / wing.tip_radius
    assert np.sum(wing.chord(z)) * (z1 - z0) / n == pytest.approx(wing.area, rel=1e-5)
    assert np.sum(ch ** 0.5 * zh ** 1.5) * dzh == pytest.approx(m.kappa1, rel=1e-5)
    assert np.sum(ch ** 0.125 * zh ** 1.125) * dzh == pytest.approx(m.kappa2, rel=1e-5)
    assert (np.sum(ch * zh ** 2) * dzh / m.lam) ** 0.5 == pytest.approx(m.z2, rel=1e-5)


def test_chord_and_leading_edge_in_the_wing_frame():
    wing = beetle_wing(0.3, BetaPlanform(0.5, 0.1, 0.7))
    z0, z1 = wing.span_range
    assert z0 == pytest.approx(0.3 * wing.c_mean) and z1 == pytest.approx(z0 + wing.length)
    assert np.all(wing.chord(np.array([z0 - 1e-4, z1 + 1e-4, 0.0])) == 0.0)
    z = np.linspace(z0, z1, 11)[1:-1]
    r = (z - z0) / wing.length
    d_over_c = wing.leading_edge(z) / wing.chord(z)
    assert d_over_c == pytest.approx(0.1 + 0.6 * r, rel=1e-12)


def test_inertia_tensor_matches_plate_quadrature():
    wing = beetle_wing(0.3)
    n_z, n_y = 2000, 400
    z0, z1 = wing.span_range
    z = z0 + (np.arange(n_z) + 0.5) * (z1 - z0) / n_z
    c, d = wing.chord(z), wing.leading_edge(z)
    u = (np.arange(n_y) + 0.5) / n_y
    y = d[:, None] - c[:, None] * u[None, :]          # points across each chord
    dA = (c[:, None] / n_y) * (z1 - z0) / n_z * np.ones((1, n_y))  # area of each point
    sig = wing.mass / wing.area
    zz = z[:, None]
    expect = sig * np.array([[np.sum((y ** 2 + zz ** 2) * dA), 0, 0],
                             [0, np.sum(zz ** 2 * dA), -np.sum(y * zz * dA)],
                             [0, -np.sum(y * zz * dA), np.sum(y ** 2 * dA)]])
    got = wing.inertia_tensor()
    assert got == pytest.approx(expect, rel=2e-4, abs=1e-4 * np.abs(expect).max())
    assert np.sum(np.ones_like(y) * dA) * sig == pytest.approx(wing.mass, rel=1e-3)


def test_table_planform_sampled_from_beta_reproduces_its_moments():
    beta = BetaPlanform(0.5, 0.2, 0.4)
    r = np.linspace(0, 1, 801)
    table = TablePlanform(tuple(r), tuple(beta.chord_hat(r)), tuple(beta.d_over_c(r)))
    a = beetle_wing(0.3, beta).moments()
    b = beetle_wing(0.3, table).moments()
    for x, y in zip((a.z1, a.z2, a.z3, a.kappa1, a.kappa2), (b.z1, b.z2, b.z3, b.kappa1, b.kappa2)):
        assert y == pytest.approx(x, rel=2e-4)


@pytest.mark.parametrize("r1", [0.0, -0.1, R1_MAX, 0.8, 1.2])
def test_r1_outside_the_beta_range_is_a_case_error(r1):
    with pytest.raises(CaseError) as e:
        BetaPlanform(r1, 0.1, 0.3)
    assert e.value.key == "wing.planform.r1"
    assert f"{R1_MAX:.4f}" in e.value.message


@pytest.mark.parametrize("key,value", [("length", -0.05), ("thickness", -0.01), ("mass", -1e-6),
                                       ("length", 0.0), ("aspect_ratio", -3.0)])
def test_negative_sizes_are_case_errors(key, value):
    kw = dict(length=0.05, aspect_ratio=3.3, root_offset=0.0, thickness=0.01, mass=1e-5)
    kw[key] = value
    with pytest.raises(CaseError) as e:
        Wing(kw["length"], kw["aspect_ratio"], BetaPlanform(0.5, 0.1, 0.3), kw["root_offset"],
             kw["thickness"], kw["mass"])
    assert e.value.key == f"wing.{key}"


def _case(**wing_over):
    wing = {"length": 0.0512, "aspect_ratio": 3.3, "root_offset": 0.3, "thickness": 0.06, "mass": 60e-6,
            "planform": {"kind": "beta", "r1": 0.44, "d_root": 0.03, "d_tip": 0.36}}
    wing.update(wing_over)
    return {"fluid": {"density": 1.225, "kinematic_viscosity": 1.494e-5}, "wing": wing,
            "kinematics": {"kind": "berman_wang", "frequency": 37.04, "phi_m": 1.53, "phi_0": 0.09, "K": 0.71,
                           "eta_m": 0.98, "eta_0": 0.04, "C_eta": 2.09, "Phi_eta": -1.46, "beta": 0.04},
            "grid": {"anything": "owned by others"}, "case": {"name": "x"}}


def test_loader_validates_model_sections_and_ignores_others():
    cfg = load_model_sections(_case())
    assert cfg.wing.planform.r1 == 0.44 and cfg.model.strips == 100
    wing = Wing.from_config(cfg.wing)
    assert wing.root_offset == pytest.approx(0.3 * 0.0512 / 3.3)
    assert wing.thickness == pytest.approx(0.06 * 0.0512 / 3.3)


@pytest.mark.parametrize("over,key", [({"thickness": -0.06}, "wing.thickness"), ({"mass": -1.0}, "wing.mass"),
                                      ({"length": -0.05}, "wing.length"), ({"span": 1.0}, "wing.span"),
                                      ({"planform": {"kind": "beta", "r1": 0.9, "d_root": 0.0, "d_tip": 0.3}},
                                       "wing.planform.r1"),
                                      ({"planform": {"kind": "ellipse"}}, "wing.planform.kind")])
def test_loader_bad_wing_input_names_the_key(over, key):
    with pytest.raises(CaseError) as e:
        load_model_sections(_case(**over))
    assert e.value.key == key

"""Quasi-steady blade-element model: revolving-wing limits, Table A.1, power identity, symmetry,
downwash models, inertial power, and bad input."""
import itertools
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ibm_solver.errors import CaseError
from ibm_solver.kinematics import AngleSamples, BermanWangAngles, Kinematics
from ibm_solver.quasisteady import coefficients as co
from ibm_solver.quasisteady import downwash as dw
from ibm_solver.quasisteady.analysis import analyse, build_model, evaluate_case, sectional_means
from ibm_solver.quasisteady.blade_element import COMPONENTS, BladeElementModel
from ibm_solver.quasisteady.inertial import inertial_power, inertial_torque, mean_positive_mechanical_power
from ibm_solver.casefile.model import load_model_case
from ibm_solver.wing import BetaPlanform, Wing

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "validation" / "reference" / "revolving_wings.toml"
RHO, NU = 1.225, 1.494e-5
BEST_FIT = dict(phi_m=1.53, phi_0=0.09, K=0.71, eta_m=0.98, eta_0=0.04, C_eta=2.09, Phi_eta=-1.46)


def beetle_wing(offset=0.3, planform=None):
    c_mean = 0.0512 / 3.3
    return Wing(0.0512, 3.3, planform or BetaPlanform(0.44, 0.03, 0.36), root_offset=offset * c_mean,
                thickness=0.06 * c_mean, mass=60e-6)


def beetle_model(strips=100, samples=240, beta=0.04, coefficients="oh2020", **over):
    wing = beetle_wing()
    kin = Kinematics(BermanWangAngles(**dict(BEST_FIT, **over)), 37.04 * 0.0512 / wing.tip_radius, beta)
    return BladeElementModel(wing, kin, RHO, NU, strips=strips, samples=samples, coefficients=coefficients)


class Revolving:
    """phi = Omega t, eta constant: a wing revolving at constant speed and pitch."""

    stroke_amplitude = 2 * np.pi

    def __init__(self, omega, eta):
        self.omega, self.eta = omega, eta

    def stroke_reversals(self):
        return 0.0, 0.5

    def evaluate(self, s, f):
        s = np.asarray(s, float)
        zero = np.zeros_like(s)
        return AngleSamples(2 * np.pi * s, zero + self.omega, zero, zero + self.eta, zero, zero)


# --- revolving-wing coefficients ----------------------------------------------------------------------

def test_table_a1_drag_at_zero_reproduced_to_the_rounding_of_its_inputs():
    rows = tomllib.loads(REFERENCE.read_text())["table_a1"]
    for row in rows:
        inputs = [row["lambda"], row["kappa1"], row["kappa2"], row["r2"]]
        re_half = 5.0 if row["Re"] == 140 else 0.5          # "Approx. 140" in the table
        corners = []
        for signs in itertools.product((-1, 1), repeat=5):
            lam, k1, k2, r2 = (v + s * 0.005 for v, s in zip(inputs, signs[:4]))
            corners.append(co.drag_at_zero_incidence(row["Re"] + signs[4] * re_half, lam, r2, k1, k2))
        nominal = co.drag_at_zero_incidence(row["Re"], row["lambda"], row["r2"], row["kappa1"], row["kappa2"])
        assert min(corners) <= row["CD0_predicted"] <= max(corners), row["wing"]
        assert abs(nominal / row["CD0_predicted"] - 1) < 0.015, row["wing"]


def test_revolving_drag_model_a18_structure():
    ar, re, lam, r2, k1, k2 = 3.3, 5000.0, 0.9, 0.55, 0.36, 0.45
    c0 = co.drag_at_zero_incidence(re, lam, r2, k1, k2)
    assert co.revolving_drag_coefficient(0.0, ar, re, lam, r2, k1, k2) == pytest.approx(c0)
    # at pi/4 the drag equals the lift (resultant normal to the chord, A.17)
    assert co.revolving_drag_coefficient(np.pi / 4, ar, re, lam, r2, k1, k2) == pytest.approx(
        co.revolving_lift_coefficient(np.pi / 4, ar))
    assert co.taha_factor(3.3) == pytest.approx(3.3 / (np.sqrt(3.3 ** 2 + 4) + 2))


@pytest.mark.parametrize("coefficients", ["oh2020", "wang2016"])
@pytest.mark.parametrize("eta", [-0.6, -1.2, -0.2])
def test_revolving_wing_reduces_to_the_revolving_coefficients(coefficients, eta):
    wing = Wing(0.05, 3.3, BetaPlanform(0.44, 0.2, 0.4), root_offset=0.005)
    omega = 60.0
    kin = Kinematics(Revolving(omega, eta), omega / (2 * np.pi))
    m = wing.moments()
    q = 0.5 * 1.2 * m.z2 ** 2 * wing.tip_radius ** 2 * omega ** 2 * wing.area   # (5.14)
    alpha = np.pi / 2 + eta
    re = wing.tip_radius * omega * wing.c_mean / 1.5e-5
    errors = []
    for strips in (200, 800):
        r = BladeElementModel(wing, kin, 1.2, 1.5e-5, strips=strips, samples=8, coefficients=coefficients).evaluate()
        assert np.ptp(r.lift()) < 1e-12 * abs(r.lift()[0])             # steady
        for c in ("pitch", "coupling", "added_mass_1", "added_mass_2"):
            assert np.max(np.abs(r.force(c))) < 1e-12 * np.abs(r.force()).max()
        cl, cd = r.lift().mean() / q, r.drag().mean() / q
        cl_ref = co.revolving_lift_coefficient(alpha, 3.3)
        if coefficients == "oh2020":
            cd_ref = co.revolving_drag_coefficient(alpha, 3.3, re, m.lam, m.z2, m.kappa1, m.kappa2)
        else:
            cd_ref = cl_ref * np.tan(alpha)                                # (A.11)
        errors.append(max(abs(cl / cl_ref - 1), abs(cd / cd_ref - 1)))
    assert errors[1] < 1e-4 and errors[1] < errors[0] / 2                 # midpoint quadrature converges


def test_wang_baseline_lift_is_constant_along_the_span_and_present_model_goes_as_one_over_z():
    m_oh, m_wang = beetle_model(coefficients="oh2020"), beetle_model(coefficients="wang2016")
    assert np.ptp(m_wang.coefficients.lift_slope) == 0
    assert m_wang.coefficients.pitch == pytest.approx(2 * np.pi * co.taha_factor(3.3))
    assert m_wang.coefficients.pitch == pytest.approx(3.53, abs=1e-2)     # "C_pit ~ 3.53" (Part I Ch. 6)
    zc = m_oh.coefficients.lift_slope * m_oh.z
    assert zc == pytest.approx(np.full_like(zc, zc[0]), rel=1e-12)
    assert m_oh.coefficients.pitch == 2.0


# --- power, torque and centres of pressure -----------------------------------------------------------

def test_power_equals_minus_force_dot_velocity_at_the_spec_centres_of_pressure():
    """P_aero = tau . omega with tau assembled from (5.7); checked as -sum F . (omega x r_cp) with the
    spec's y_cp formulas (5.10)-(5.13) and the README's corrected pitch centre."""
    model = beetle_model(strips=60, samples=120)
    w = dw.explicit_steady_downwash(model)
    r = model.evaluate(w)
    z, c, d = model.z, model.c, model.d
    om = model.omega
    vex, vey = model.effective_velocity(w)
    alpha_e = np.arccos(np.clip(vey / np.hypot(vex, vey), -1, 1))
    ycp = {"sweep": d - c / np.pi * alpha_e,
           "pitch": np.broadcast_to(3 * (d ** 4 + (d - c) ** 4) / (4 * (d ** 3 + (d - c) ** 3)), vex.shape),
           "coupling": np.where(vey >= 0, d - c / 4, d - 3 * c / 4),
           "added_mass_1": np.broadcast_to(d - c / 2, vex.shape),
           "added_mass_2": np.broadcast_to(d - (9 * c - 16 * d) * c / (16 * c - 32 * d), vex.shape)}
    total = np.zeros(model.n_t)
    for name in COMPONENTS:
        fx, fy = r.strip_force(name)
        fy = np.zeros_like(fx) if fy is None else fy
        y = ycp[name]
        # velocity of the point (0, y, z): omega x r = (om_y z - om_z y, -om_x z, om_x y)
        vx = om[:, 1:2] * z - om[:, 2:3] * y
        vy = -om[:, 0:1] * z
        p = -(fx * vx + fy * vy).sum(1)
        assert p == pytest.approx(r.power(name), rel=1e-9, abs=1e-9 * np.abs(r.power()).max()), name
        total += p
    assert total == pytest.approx(r.power(), rel=1e-9, abs=1e-9 * np.abs(r.power()).max())
    assert np.einsum("ij,ij->i", r.torque(), om) == pytest.approx(r.power())


def test_pitching_power_is_never_negative():
    for d_root, d_tip in ((0.03, 0.36), (0.0, 1.0), (0.5, 0.5), (0.9, 0.2)):
        wing = beetle_wing(planform=BetaPlanform(0.44, d_root, d_tip))
        kin = Kinematics(BermanWangAngles(**BEST_FIT), 34.0, 0.04)
        r = BladeElementModel(wing, kin, RHO, NU, strips=50, samples=120).evaluate()
        # the pitching moment's power y_cp dF_x^pit omega_z (README item 4)
        p = r.components["pitch"].dM * r.omega[:, 2:3]
        assert np.all(p >= 0.0)
        assert p.max() > 0


def test_vertical_force_formula_equals_inertial_Y_component():
    r = beetle_model(beta=0.3, phi_0=0.2).evaluate()
    for c in (None, "sweep", "added_mass_2"):
        assert r.vertical_force(c) == pytest.approx(r.inertial_force(c)[:, 1], rel=1e-12, abs=1e-15)


def test_lift_is_the_stroke_plane_normal_component():
    r = beetle_model(beta=0.0).evaluate()
    # with beta = 0 the stroke-plane normal is Y
    assert r.lift() == pytest.approx(r.inertial_force()[:, 1], rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("downwash", ["none", "steady"])
def test_symmetric_kinematics_give_zero_mean_horizontal_force(downwash):
    sym = beetle_model(beta=0.0, phi_0=0.0, eta_0=0.0, Phi_eta=-1.1)
    res, _ = evaluate_case(sym, downwash)
    f = res.inertial_force()
    scale = np.abs(f).max()
    assert abs(f[:, 0].mean()) < 1e-12 * scale
    # the assertion can fail: an offset pitch breaks the symmetry
    asym = beetle_model(beta=0.0, phi_0=0.0, eta_0=0.15, Phi_eta=-1.1)
    fa = evaluate_case(asym, downwash)[0].inertial_force()
    assert abs(fa[:, 0].mean()) > 1e-3 * scale


# --- downwash -----------------------------------------------------------------------------------------

def test_explicit_downwash_solves_the_linearized_matching():
    model = beetle_model()
    lift0 = dw.mean_strip_lift_per_span(model)
    w = dw.explicit_steady_downwash(model, lift0)
    i_bar = model.lift_sensitivity().mean(0)
    assert np.all(w > 0) and np.all(i_bar < 0)
    lhs = 2 * RHO * model.kinematics.stroke_amplitude * model.z * w ** 2
    assert lhs == pytest.approx(i_bar * w + lift0, rel=1e-10, abs=1e-12 * lift0.max())   # (5.32)
    # the linear term approximates the derivative of the whole model's lift in w (assumptions (i)-(iii))
    h = 1e-4
    fd = (dw.mean_strip_lift_per_span(model, np.full(model.n_s, h)) - lift0) / h
    assert fd == pytest.approx(i_bar, rel=2e-2)
    # and is the exact derivative of the inviscid sweep lift
    base = beetle_model(coefficients="wang2016")
    sweep_lift = lambda w: base.evaluate(w).strip_lift("sweep").mean(0) / base.dz  # noqa: E731
    fd = (sweep_lift(np.full(base.n_s, h)) - sweep_lift(np.zeros(base.n_s))) / h
    assert fd == pytest.approx(base.lift_sensitivity().mean(0), rel=1e-4)


def test_explicit_and_iterative_downwash_agree_within_a_few_percent():
    model = beetle_model()
    w_exp = dw.explicit_steady_downwash(model)
    w_it, n = dw.iterative_steady_downwash(model)
    assert n < 20
    a = 2 * RHO * model.kinematics.stroke_amplitude * model.z
    residual = dw.mean_strip_lift_per_span(model, w_it) - a * w_it ** 2
    assert np.max(np.abs(residual)) < 1e-8 * np.max(a * w_it ** 2)
    assert np.max(np.abs(w_it - w_exp)) / w_it.max() < 0.05
    s_exp, s_it = analyse(model.evaluate(w_exp)), analyse(model.evaluate(w_it))
    for key in ("lift", "drag", "P_aero"):
        assert abs(s_exp.means[key] / s_it.means[key] - 1) < 0.01, key
    assert not np.allclose(w_it, w_exp, rtol=1e-4)     # they are different solutions


def test_sawtooth_with_k_zero_equals_the_steady_model():
    model = beetle_model()
    w_t, w_bar = dw.sawtooth_downwash(model, 0.0)
    w = dw.explicit_steady_downwash(model)
    assert w_bar == pytest.approx(w, rel=1e-13)
    assert w_t == pytest.approx(np.broadcast_to(w, w_t.shape), rel=1e-13)
    assert model.evaluate(w_t).power() == pytest.approx(model.evaluate(w).power(), rel=1e-12)


def test_sawtooth_profile_mean_and_mean_square():
    model = beetle_model(samples=2000)
    k = 0.7
    w_t, w_bar = dw.sawtooth_downwash(model, k)
    assert w_t.mean(0) == pytest.approx(w_bar, rel=2e-3)
    assert (w_t ** 2).mean(0) == pytest.approx(w_bar ** 2 * (1 + k * k / 3), rel=2e-3)
    s = dw.sawtooth_of(model)
    assert s(np.array([0.0])) == pytest.approx([0.0]) and s(np.array([0.5 * model.period - 1e-12]))[0] == pytest.approx(-2.0)
    with pytest.raises(CaseError) as e:
        dw.sawtooth_downwash(model, 1.5)
    assert e.value.key == "model.k"


def test_downwash_quadratic_without_real_root_is_a_case_error():
    # pitch flipped by half a period: the trailing edge leads and the mean lift is strongly negative
    model = beetle_model(Phi_eta=-1.46 + np.pi, eta_m=1.3, eta_0=0.0, C_eta=4.0)
    assert dw.mean_strip_lift_per_span(model).min() < 0
    with pytest.raises(CaseError) as e:
        dw.explicit_steady_downwash(model)
    assert e.value.key == "model.downwash" and "no real root" in e.value.message


# --- inertial and mechanical power ----------------------------------------------------------------------

def test_inertial_power_matches_kinetic_energy_rate_and_averages_to_zero():
    model = beetle_model(samples=400)
    inertia = model.wing.inertia_tensor()
    p = inertial_power(inertia, model.omega, model.psi)
    tau = inertial_torque(inertia, model.omega, model.psi)
    assert np.einsum("ij,ij->i", tau, model.omega) == pytest.approx(p, rel=1e-10, abs=1e-12 * np.abs(p).max())
    ke = 0.5 * np.einsum("ij,jk,ik->i", model.omega, inertia, model.omega)
    dt = model.period / model.n_t
    dke = (np.roll(ke, -1) - np.roll(ke, 1)) / (2 * dt)
    assert dke == pytest.approx(p, rel=0, abs=2e-3 * np.abs(p).max())
    assert abs(p.mean()) < 1e-10 * np.abs(p).max()
    pa = model.evaluate().power()
    assert mean_positive_mechanical_power(pa, p) >= max(pa.mean(), 0)


# --- the whole case ---------------------------------------------------------------------------------------

def test_beetle_case_summary_is_consistent():
    cfg = load_model_case(ROOT / "cases" / "beetle_qs.toml")
    model = build_model(cfg)
    assert model.kinematics.frequency == pytest.approx(37.04 * 0.0512 / (0.0512 + 0.3 * 0.0512 / 3.3))
    res, info = evaluate_case(model, "steady")
    s = analyse(res)
    d = s.as_dict()
    sc = s.scales
    assert sc.U == pytest.approx(2 * 3.06 * 37.04 * 0.0512, rel=1e-12)
    assert sc.S == pytest.approx(0.0512 ** 2 / 3.3)
    assert d["pair"]["F_Y_mN"] == pytest.approx(2e3 * s.means["F_Y"])
    assert d["single_wing"]["C_FY"] == pytest.approx(2 * s.means["F_Y"] / (RHO * sc.U ** 2 * sc.S))
    eta = d["single_wing"]["C_FY"] ** 1.5 / (np.sqrt(2 * 3.06 * 3.3 * np.cos(0.04)) * d["single_wing"]["C_P_aero"])
    assert d["eta_aero"] == pytest.approx(eta)
    comp_sum = sum(s.components[c]["F_Y"] for c in COMPONENTS)
    assert comp_sum == pytest.approx(s.means["F_Y"], rel=1e-12)
    # the downwash lowers lift and power compared with w = 0
    s0 = analyse(evaluate_case(model, "none")[0])
    assert s.means["F_Y"] < s0.means["F_Y"] and s.means["P_aero"] < s0.means["P_aero"]
    sec = sectional_means(res)
    lift_from_sections = np.sum(sec["C_l"] * 0.5 * RHO * (model.z * np.sqrt(np.mean(model.angles.dphi ** 2))) ** 2
                                * model.c * model.dz)
    assert lift_from_sections == pytest.approx(s.means["lift"], rel=1e-10)

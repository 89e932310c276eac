"""Tests of the physical parameters, fluids and derived nondimensional groups (efn_jax._core._params)."""

import math

import jax
import jax.numpy as jnp
import mpmath as mp
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from efn_jax._core._params import (
    FLUID_PRESETS,
    PAPER_QUOTED_TAU,
    Actuator,
    Fluid,
    fluid,
    rectangular_channel_conductance,
)

TABLE_I = dict(
    E=2.0e6,
    rho=1100.0,
    h=0.012,
    w=0.09,
    L=0.2,
    l=3.25,
    h_f=0.002,
    A_P=9.7,
    lam=0.15,
    phi=125.0,
    zeta=0.11,
)


def _q1_double_sine_series(aspect: float) -> float:
    """Q₁ from the double sine series of ∇²U = −1 on [0, a]×[0, 1], summed by mpmath.

    U = Σ_{m,n odd} 16/(π⁴ m n (m²/a² + n²)) sin(mπY/a) sin(nπZ), so
    Q₁ = Σ_{m,n odd} 64 a/(π⁶ m² n² (m²/a² + n²)); mpmath's nsum extrapolates the slowly
    converging double tail. Independent of the single tanh series used by the library.
    """
    mp.mp.dps = 25
    a = mp.mpf(aspect)

    def term(i, j):
        m, n = 2 * i - 1, 2 * j - 1
        return 64 * a / (mp.pi**6 * m**2 * n**2 * (m**2 / a**2 + n**2))

    return float(mp.nsum(term, [1, mp.inf], [1, mp.inf]))


def _q1_finite_difference(n: int) -> float:
    """Q₁ of the unit square by the 5-point Laplacian on an n×n interior grid (trapezoid ∫U)."""
    dx = 1.0 / (n + 1)
    t = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n)) / dx**2
    lap = sp.kronsum(t, t, format="csc")
    u = spla.spsolve(lap, np.ones(n * n))
    return float(u.sum() * dx * dx)  # boundary values are zero, so trapezoid = plain sum


# ---------------------------------------------------------------------------------------------
# Q₁


def test_q1_square_matches_double_series():
    q1 = float(rectangular_channel_conductance(1.0))
    # mpmath at 25 digits gives the double series to ≲1e-15 relative; the library's series is
    # float64-exact, so a 1e-12 tolerance is a few hundred ulp of headroom.
    assert q1 == pytest.approx(_q1_double_sine_series(1.0), rel=1e-12)
    assert q1 == pytest.approx(0.0351442537387884, rel=1e-13)
    # The paper rounds to 0.035 (two significant figures).
    assert abs(q1 - 0.035) < 5e-4


@pytest.mark.slow
@pytest.mark.parametrize("aspect", [0.25, 0.5, 2.0, 3.0, 10.0])
def test_q1_rectangles_match_double_series(aspect):
    q1 = float(rectangular_channel_conductance(aspect))
    assert q1 == pytest.approx(_q1_double_sine_series(aspect), rel=1e-11)


def test_q1_symmetry_in_sides():
    # Q of an a×1 rectangle equals a⁴ times Q of the 1×(1/a) one (Q scales as length⁴).
    for a in [0.3, 0.7, 1.0, 1.5, 4.0]:
        lhs = float(rectangular_channel_conductance(a))
        rhs = a**4 * float(rectangular_channel_conductance(1.0 / a))
        assert lhs == pytest.approx(rhs, rel=1e-14)


def test_q1_square_matches_richardson_extrapolated_finite_differences():
    # 5-point FD has an h² error expansion (the right-angle corners add only higher-order
    # h⁴ log h terms for this data); two Richardson steps on n = 31, 63, 127 (h halving)
    # reach 2.5e-8 relative (raw n = 127: 2e-4), so 1e-7 is what this reference supports.
    qs = [_q1_finite_difference(n) for n in (31, 63, 127)]
    r1 = [(4 * qs[i + 1] - qs[i]) / 3 for i in range(2)]
    r2 = (16 * r1[1] - r1[0]) / 15
    assert float(rectangular_channel_conductance(1.0)) == pytest.approx(r2, rel=1e-7)


def test_q1_wide_channel_tends_to_parallel_plates():
    # Parallel plates with edge correction: Q ≈ (a/12)(1 − 0.630/a); the neglected terms are
    # O(e^{−πa}), so at a = 20 the two agree to the 3-digit coefficient's rounding.
    for a in [10.0, 20.0, 100.0]:
        q1 = float(rectangular_channel_conductance(a))
        plates = a / 12.0 * (1.0 - 192.0 / math.pi**5 * (31 / 32) * 1.0369277551433699 / a)
        assert q1 == pytest.approx(plates, rel=1e-12)
        assert q1 == pytest.approx(a / 12 * (1 - 0.630 / a), rel=5e-4 / a)
        assert q1 / (a / 12) == pytest.approx(1.0, abs=0.64 / a)


def test_q1_rejects_bad_input():
    with pytest.raises(ValueError, match="aspect"):
        rectangular_channel_conductance(-1.0)
    with pytest.raises(ValueError, match="n_terms"):
        rectangular_channel_conductance(1.0, n_terms=0)


# ---------------------------------------------------------------------------------------------
# Table I beam


def test_omega_and_first_frequency():
    act = Actuator.gamus2018()
    E, rho, h, L = 2.0e6, 1100.0, 0.012, 0.2
    omega_hand = (h / L**2) * math.sqrt(E / (12 * rho))
    assert float(act.omega) == pytest.approx(omega_hand, rel=1e-14)
    assert float(act.omega) == pytest.approx(3.6927, abs=1e-4)
    f1 = float(act.natural_frequency_hz(1))
    assert f1 == pytest.approx(1.8751040687**2 * omega_hand / (2 * math.pi), rel=1e-10)
    # ≈ 2.07 Hz: within the ~3 Hz band of the paper's Fig. 6, which shows the first resonance.
    assert f1 == pytest.approx(2.066, abs=1e-3)
    assert float(act.natural_frequency_hz(2)) == pytest.approx(
        4.6940911330**2 * omega_hand / (2 * math.pi), rel=1e-10
    )


def test_beam_section():
    act = Actuator.gamus2018()
    assert float(act.second_moment) == pytest.approx(0.09 * 0.012**3 / 12, rel=1e-15)
    assert float(act.area) == pytest.approx(0.09 * 0.012, rel=1e-15)
    assert float(act.mass_per_length) == pytest.approx(1100 * 0.09 * 0.012, rel=1e-15)


def test_layout_groups():
    act = Actuator.gamus2018()
    assert float(act.segment_length) == pytest.approx(0.122, rel=1e-14)
    phi_star = 3.25 / (0.122 * 0.2)
    assert float(act.phi_star) == pytest.approx(phi_star, rel=1e-14)
    assert float(act.phi_bar) == pytest.approx(125.0 / phi_star, rel=1e-14)
    assert float(act.length_ratio) == pytest.approx(0.2 / 3.25, rel=1e-15)
    assert float(act.c_phi) == pytest.approx(1.0, abs=1e-14)
    # Also for a different, still consistent layout.
    other = Actuator.gamus2018(phi=40.0, l=1.7)
    assert float(other.c_phi) == pytest.approx(1.0, abs=1e-14)
    assert float(act.epsilon) == pytest.approx(0.002 / 3.25, rel=1e-15)


def test_gain_and_static_deflection():
    act = Actuator.gamus2018()
    phi_star = 3.25 / (0.122 * 0.2)
    K = 0.15 * phi_star * 0.2**2 / 0.012
    assert float(act.gain) == pytest.approx(K, rel=1e-14)
    assert float(act.gain) == pytest.approx(66.598, abs=1e-3)
    # 1 bar: P̄ = 0.05; tip = K Φ̄ P̄/2 h = 18.75 mm.
    tip = float(act.static_tip_deflection(1e5))
    assert tip == pytest.approx(K * (125 / phi_star) * 0.05 / 2 * 0.012, rel=1e-14)
    assert tip == pytest.approx(0.01875, rel=1e-12)
    assert float(act.nondimensional_pressure(1e5)) == pytest.approx(0.05)
    assert float(act.to_time(act.omega)) == pytest.approx(1.0)
    assert float(act.to_deflection(2.0)) == pytest.approx(0.024)


# ---------------------------------------------------------------------------------------------
# τ: Table I against the paper's quoted values


def _tau_by_hand(mu: float) -> float:
    E, rho, h, w, L, l, h_f, A_P = 2.0e6, 1100.0, 0.012, 0.09, 0.2, 3.25, 0.002, 9.7
    q1 = 0.0351442537387884
    omega = math.sqrt(E * (w * h**3 / 12) / (rho * w * h * L**4))
    eps = h_f / l
    return omega * mu * A_P / (q1 * E * eps**2)


# Quoted/table ratio, per paper base name: the quoted τ span 4 decades, the viscosities 5.
_EXPECTED_TAU = {
    "air": 0.0242223,
    "water": 1.34569,
    "glycerol": 1897.42,
    "air_paper": 0.0134569,
    "water_paper": 1.34569,
    "glycerol_paper": 1345.69,
}


def test_tau_table_versus_paper(capsys):
    act = Actuator.gamus2018()
    lines = []
    for name, mu in FLUID_PRESETS.items():
        tau = float(act.tau(name))
        assert tau == pytest.approx(_tau_by_hand(mu), rel=1e-12)
        assert tau == pytest.approx(_EXPECTED_TAU[name], rel=1e-5)
        quoted = PAPER_QUOTED_TAU[name.removesuffix("_paper")]
        lines.append(f"{name:15s} mu={mu:.3g} Pa s  tau_table={tau:.4g}  tau_paper={quoted:g}")
        if name.endswith("_paper"):
            ratio = tau / quoted
            # The documented discrepancy, kept stable: ×135 for air and water, ×1346 glycerol.
            expected_ratio = 1345.69 if name.startswith("glycerol") else 134.569
            assert ratio == pytest.approx(expected_ratio, rel=1e-5)
            assert 100 <= ratio < 2000
    with capsys.disabled():
        print("\n" + "\n".join(lines))
    # Flow time of water, in seconds.
    assert float(act.flow_time("water")) == pytest.approx(_tau_by_hand(1e-3) / 3.6927447, rel=1e-6)


def test_model_parameters():
    act = Actuator.gamus2018()
    table = act.model_parameters("water")
    assert set(table) == {"tau", "zeta", "gain", "length_ratio", "phi_bar"}
    assert all(isinstance(v, float) for v in table.values())
    assert table["tau"] == pytest.approx(_tau_by_hand(1e-3), rel=1e-12)
    assert table["zeta"] == 0.11
    for name in ["water", "water_paper"]:
        assert act.model_parameters(name, tau_source="paper")["tau"] == 1e-2
    assert act.model_parameters(Fluid.preset("glycerol"), "paper")["tau"] == 1.0
    with pytest.raises(ValueError, match="paper"):
        act.model_parameters(0.5, tau_source="paper")
    with pytest.raises(ValueError, match="tau_source"):
        act.model_parameters("air", tau_source="guess")


def test_summary():
    act = Actuator.gamus2018()
    s = act.summary()
    assert "tau" not in s
    assert s["segment_length_m"] == pytest.approx(0.122)
    s = act.summary("air")
    assert s["tau"] == pytest.approx(_EXPECTED_TAU["air"], rel=1e-5)
    assert s["tau_paper"] == 1e-4
    assert all(isinstance(v, float) for v in s.values())


# ---------------------------------------------------------------------------------------------
# fluids


def test_fluid_presets():
    assert float(Fluid.preset("water").viscosity) == 1e-3
    assert float(Fluid.preset("Glycerol").viscosity) == 1.41
    assert float(fluid("air").viscosity) == 1.8e-5
    assert float(fluid("air_paper").viscosity) == 1e-5
    assert fluid("glycerol_paper").base_name == "glycerol"
    assert fluid(2e-3).name == "custom"
    f = Fluid("oil", 0.1)
    assert fluid(f) is f


def test_unknown_fluid_suggests():
    with pytest.raises(ValueError, match="glycerol") as info:
        Fluid.preset("glycerin")
    assert "water_paper" in str(info.value)


@pytest.mark.parametrize("bad", [0.0, -1e-3, math.nan, math.inf])
def test_fluid_rejects_bad_viscosity(bad):
    with pytest.raises(ValueError, match=r"Fluid\.viscosity") as info:
        Fluid("x", bad)
    assert repr(bad) in str(info.value)


# ---------------------------------------------------------------------------------------------
# validation

_BAD = [
    ("E", -2e6),
    ("E", 0.0),
    ("rho", math.nan),
    ("h", -0.012),
    ("w", math.inf),
    ("L", 0.0),
    ("l", -3.25),
    ("h_f", -0.002),
    ("A_P", 0.0),
    ("lam", -0.15),
    ("phi", math.nan),
    ("zeta", -0.1),
    ("zeta", 1.0),
    ("zeta", math.inf),
    ("channel_aspect", 0.0),
    ("l", 0.15),  # shorter than the beam
    ("h_f", 0.02),  # taller than the beam
]


@pytest.mark.parametrize(("name", "value"), _BAD)
def test_invalid_parameters_are_named(name, value):
    with pytest.raises(ValueError) as info:
        Actuator.gamus2018(**{name: value})
    msg = str(info.value)
    assert f"Actuator.{name}" in msg
    assert repr(value) in msg


def test_h_f_must_be_shorter_than_channel():
    with pytest.raises(ValueError, match=r"Actuator\.h_f.*Actuator\.l"):
        Actuator.gamus2018(h=10.0, h_f=4.0)


@pytest.mark.parametrize("value", ["big", None, True, 1 + 2j])
def test_non_numeric_rejected(value):
    with pytest.raises((TypeError, ValueError), match=r"Actuator\.E"):
        Actuator.gamus2018(E=value)


def test_non_scalar_rejected():
    with pytest.raises(ValueError, match=r"Actuator\.h.*shape"):
        Actuator.gamus2018(h=np.array([0.012, 0.01]))


def test_integers_accepted():
    act = Actuator.gamus2018(E=2_000_000, rho=1100)
    assert jnp.issubdtype(act.E.dtype, jnp.floating)
    assert float(act.omega) == pytest.approx(float(Actuator.gamus2018().omega), rel=1e-15)


def test_explicit_constructor_matches_preset():
    act = Actuator(**TABLE_I)
    assert float(act.tau("water")) == pytest.approx(float(Actuator.gamus2018().tau("water")))


# ---------------------------------------------------------------------------------------------
# float32 and differentiability


def test_float32(float32):
    act = Actuator.gamus2018()
    assert act.E.dtype == jnp.float32
    # float32 rounding (~6e-8) through chains of ≲10 operations: 1e-5 relative is ample.
    checks = {
        "omega": (act.omega, 3.692744729379981),
        "f1": (act.natural_frequency_hz(1), 2.0664274912180893),
        "q1": (act.conductance, 0.0351442537387884),
        "gain": (act.gain, 66.59836065573772),
        "phi_bar": (act.phi_bar, 0.9384615384615385),
        "c_phi": (act.c_phi, 1.0),
        "tau_air": (act.tau("air_paper"), 0.013456850584721685),
        "tau_glycerol": (act.tau("glycerol"), 1897.4159324457576),
        "tip": (act.static_tip_deflection(1e5), 0.01875),
    }
    for key, (value, ref) in checks.items():
        assert value.dtype == jnp.float32, key
        assert np.isfinite(float(value)), key
        assert float(value) == pytest.approx(ref, rel=1e-5), key


def test_gradients():
    act = Actuator.gamus2018()
    mu = 1e-3
    dtau = jax.grad(lambda m: act.tau(Fluid("x", m)))(mu)
    # τ is linear in μ.
    assert float(dtau) == pytest.approx(float(act.tau("water")) / mu, rel=1e-13)

    def gain_of(lam):
        return Actuator.gamus2018(lam=lam).gain

    phi_star = 3.25 / (0.122 * 0.2)
    assert float(jax.grad(gain_of)(0.15)) == pytest.approx(phi_star * 0.2**2 / 0.012, rel=1e-13)
    # Ω ∝ h: dΩ/dh = Ω/h; jit with a traced field must skip validation and still work.
    domega = jax.jit(jax.grad(lambda h: Actuator.gamus2018(h=h).omega))(0.012)
    assert float(domega) == pytest.approx(3.692744729379981 / 0.012, rel=1e-12)
    dq = jax.grad(lambda a: rectangular_channel_conductance(a))(2.0)
    fd = (
        float(rectangular_channel_conductance(2.0 + 1e-5))
        - float(rectangular_channel_conductance(2.0 - 1e-5))
    ) / 2e-5
    assert float(dq) == pytest.approx(fd, rel=1e-8)


def test_vmap_over_viscosity():
    act = Actuator.gamus2018()
    mus = jnp.array([1e-5, 1e-3, 1.0])
    taus = jax.vmap(lambda m: act.tau(Fluid("x", m)))(mus)
    np.testing.assert_allclose(taus, [_tau_by_hand(float(m)) for m in mus], rtol=1e-12)

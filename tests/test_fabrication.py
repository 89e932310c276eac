"""From Φ(X) to a chamber pattern: placement, walls, round trip, drawings (efn_jax._fabrication).

References: the box-chamber static tip in closed form (``∫_box (1 − ξ) dξ`` is the footprint
times ``1 − X_i`` exactly, a linear integrand), the midpoint sum ``Σ(1 − (i−½)/n)/n = ½``, an
independent constrained least-squares solve (scipy SLSQP) for the wall projection, XML and
ezdxf read-backs of the drawings, and a time-domain (lti) re-simulation of the built design.
"""

import sys
import xml.etree.ElementTree as ET

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax._fabrication import _isotonic

# A small beam: 60 mm, 2 mm chambers, 2 mm walls (pitch 4 mm): at most 14 chambers.
GEOM = ej.ChamberGeometry(
    L_mm=60.0,
    w_mm=20.0,
    chamber_width_mm=2.0,
    segment_length_mm=16.0,
    min_wall_mm=2.0,
    phi_star=150.0,
    phi_bar=1.0,
    length_ratio=0.05,
)
BASE = ej.Model(tau=1e-2, zeta=0.3, gain=1.0, length_ratio=0.05, n_modes=4, n_pressure_modes=8)
ISO = ej.Isolate(2, band=(0.0, 40.0), inviscid=True)


@pytest.fixture(scope="module")
def built():
    """Ψ_2'' as ten chambers, and what building it costs (shared: compiling is the cost)."""
    pattern = ej.chamber_pattern(ej.ModeIsolating(2), GEOM, n_chambers=10)
    return pattern, ej.fabrication_loss(ISO, BASE, ej.ModeIsolating(2), pattern)


def test_geometry_of_table_one():
    act = ej.Actuator.gamus2018()
    g = ej.ChamberGeometry.from_actuator(act)
    # b = h_f = 2 mm, wall = h_f: pitch 4 mm; φ* = l/(l_f L) with l_f = (l − L)/(φL) = 122 mm.
    assert g.chamber_width_mm == pytest.approx(2.0, rel=1e-15)
    assert g.segment_length_mm == pytest.approx(122.0, rel=1e-14)
    assert g.phi_max == pytest.approx(1e3 / (4.0 * 3.25 / (0.122 * 0.2)), rel=1e-14)
    assert g.max_chambers == 49  # centres in [3, 197] mm, (197 − 3)/4 + 1 = 49.5
    # The actuator's own 25 chambers: ∫Φ̄ dX · φ* L = φ L = 25.
    pattern = ej.chamber_pattern(ej.Uniform(float(act.phi_bar)), g)
    assert pattern.n_chambers == 25
    np.testing.assert_allclose(pattern.x_mm, 8.0 * (np.arange(25) + 0.5), rtol=0, atol=1e-9)


@pytest.mark.slow
def test_uniform_pattern_has_the_uniform_stroke():
    # Uniform Φ̄ = 8/(φ* L): 8 chambers at (i − ½)L/8; Σ(1 − X_i)/n = ½, so the built layout's
    # static tip is exactly the continuous −K Φ̄/2.
    phi_bar = 8.0 / (GEOM.phi_star * GEOM.L_mm * 1e-3)
    pattern = ej.chamber_pattern(ej.Uniform(phi_bar), GEOM)
    assert pattern.n_chambers == 8
    np.testing.assert_allclose(pattern.x_mm, 7.5 * (np.arange(8) + 0.5), atol=1e-9)
    assert np.all(pattern.side == 1) and np.max(np.abs(pattern.displacement_mm)) < 1e-9
    built = eqx.tree_at(lambda m: m.layout, BASE, pattern.layout())
    tip = float(built.static_deflection(1.0))
    assert tip == pytest.approx(-0.5 * phi_bar, rel=1e-12)


@pytest.mark.slow
def test_box_chambers_static_tip_in_closed_form(built):
    pattern, loss = built
    X = pattern.x_mm / GEOM.L_mm
    # Each chamber carries 1/(φ* L) of ∫Φ, centred at X_i: I₂[Φ](1) = Σ s_i (1 − X_i)/(φ* L).
    expected = -np.sum(pattern.side * (1.0 - X)) / (GEOM.phi_star * GEOM.L_mm * 1e-3)
    assert loss["buildable"]["static_tip"] == pytest.approx(expected, rel=1e-12)
    # Ψ_2'' changes sign once: chambers switch side once, and the walls hold.
    assert pattern.summary()["side_changes"] == 1
    assert np.min(np.diff(pattern.x_mm)) >= GEOM.pitch_mm - 1e-9
    lo, hi = GEOM.bounds_mm
    assert pattern.x_mm.min() >= lo - 1e-12 and pattern.x_mm.max() <= hi + 1e-12


def test_wall_projection_is_the_least_squares_one():
    from scipy.optimize import minimize

    # A layout denser than Φ_max near the clamp: the quantile positions violate the pitch.
    dense = ej.Segments([3.0 * GEOM.phi_max, 0.2], edges=[0.0, 0.2, 1.0])
    pattern = ej.chamber_pattern(dense, GEOM, n_chambers=9)
    target = pattern.x_mm - pattern.displacement_mm
    p, (lo, hi) = GEOM.pitch_mm, GEOM.bounds_mm
    cons = [{"type": "ineq", "fun": lambda x, i=i: x[i + 1] - x[i] - p} for i in range(8)]
    ref = minimize(
        lambda x: np.sum((x - target) ** 2),
        np.linspace(lo, hi, 9),
        jac=lambda x: 2 * (x - target),
        bounds=[(lo, hi)] * 9,
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 500},
    )
    # SLSQP may end on "positive directional derivative" at the optimum itself: compare the
    # cost (ours must be no worse) and the point (to SLSQP's accuracy).
    cost = np.sum((pattern.x_mm - target) ** 2)
    assert cost <= ref.fun * (1 + 1e-9) + 1e-12
    np.testing.assert_allclose(pattern.x_mm, ref.x, atol=1e-4)
    assert np.max(np.abs(pattern.displacement_mm)) > 1.0  # the walls really moved chambers


def test_isotonic_regression_against_brute_force():
    y = np.array([3.0, 1.0, 2.0, 0.5, 4.0, 3.5])
    fit = _isotonic(y)
    assert np.all(np.diff(fit) >= 0)
    # pool-adjacent-violators: blocks {3, 1, 2, 0.5} → 1.625, {4, 3.5} → 3.75
    np.testing.assert_allclose(fit, [1.625] * 4 + [3.75] * 2, rtol=1e-15)


@pytest.mark.slow
def test_round_trip_gives_the_reported_leakage_and_stroke(tmp_path, built):
    pattern, loss = built
    back = ej.read_chamber_table(pattern.to_csv(tmp_path / "chambers.csv"))
    np.testing.assert_array_equal(back.x_mm, pattern.x_mm)
    np.testing.assert_array_equal(back.side, pattern.side)
    assert back.geometry == pattern.geometry
    model = eqx.tree_at(lambda m: m.layout, BASE, back.layout())
    report = ISO.report(model)
    assert (
        abs(report["leakage"] - loss["buildable"]["leakage"])
        <= 1e-12 * loss["buildable"]["leakage"]
    )
    tip = float(model.static_deflection(1.0))
    assert abs(tip - loss["buildable"]["static_tip"]) <= 1e-12 * abs(tip)
    # Ψ_2'' is exact inviscid (leakage ~0); ten discrete chambers are not.
    assert loss["continuous"]["leakage"] < 1e-20
    assert 1e-6 < loss["buildable"]["leakage"] < 1.0
    # The continuous layout was rescaled to the pattern's 10 chambers' worth of channel.
    assert loss["budget_factor"] * float(ej.ModeIsolating(2).arc_length(1.0)) == pytest.approx(
        10.0 / (GEOM.phi_star * GEOM.L_mm * 1e-3), rel=1e-12
    )


@pytest.mark.slow
def test_built_design_settles_at_the_reported_stroke_in_time(built):
    # Independent evaluation: an lti step response of the built layout; with ζ = 0.3 every
    # beam mode has decayed by e^{−0.3·150} ≈ 3e-20 at T = 150 and τ = 1e-2 the pressure too.
    pattern, loss = built
    model = eqx.tree_at(lambda m: m.layout, BASE, pattern.layout())
    r = ej.response(model, ej.Step(1.0), jnp.asarray([0.0, 75.0, 150.0]), method="lti")
    assert float(r.tip[-1]) == pytest.approx(loss["buildable"]["static_tip"], rel=1e-9)


@pytest.mark.slow
def test_svg_drawing_is_dimensioned_xml(tmp_path, built):
    pattern, _ = built
    root = ET.parse(pattern.to_svg(tmp_path / "c.svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    rects = root.findall(".//s:g[@id='chambers']/s:rect", ns)
    assert len(rects) == 10
    ox = float(root.find(".//s:g[@id='beam']/s:rect", ns).get("x"))
    left = np.array([float(r.get("x")) for r in rects]) - ox
    np.testing.assert_allclose(left + 1.0, pattern.x_mm, atol=1e-5)
    far = [r for r in rects if r.get("class") == "far"]
    assert len(far) == int(np.sum(pattern.side < 0)) and all(r.get("stroke-dasharray") for r in far)
    labels = [float(t.text) for t in root.findall(".//s:text[@class='dim-x']", ns)]
    np.testing.assert_allclose(labels, pattern.x_mm, atol=0.005 + 1e-12)
    assert root.find(".//s:text[@class='dim-L']", ns).text == "L = 60.00"


@pytest.mark.slow
def test_dxf_drawing_reads_back(tmp_path, built):
    ezdxf = pytest.importorskip("ezdxf")
    pattern, _ = built
    doc = ezdxf.readfile(pattern.to_dxf(tmp_path / "c.dxf"))
    msp = doc.modelspace()
    near = msp.query("LWPOLYLINE[layer=='CHAMBERS_NEAR']")
    far = msp.query("LWPOLYLINE[layer=='CHAMBERS_FAR']")
    assert len(near) == int(np.sum(pattern.side > 0)) and len(far) == int(np.sum(pattern.side < 0))
    centres = sorted(np.mean([p[0] for p in e.get_points()]) for e in list(near) + list(far))
    np.testing.assert_allclose(centres, pattern.x_mm, atol=1e-9)
    assert doc.layers.get("CHAMBERS_FAR").dxf.linetype == "DASHED"
    assert len(msp.query("DIMENSION")) == 2 + 10


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="n_chambers = 15 does not fit: at most 14"):
        ej.chamber_pattern(ej.Uniform(1.0), GEOM, n_chambers=15)
    with pytest.raises(ValueError, match="min_wall_mm must be a finite length > 0"):
        ej.ChamberGeometry(60.0, 20.0, 2.0, 16.0, 0.0, 150.0)
    with pytest.raises(ValueError, match="not a chamber table"):
        ej.read_chamber_table("# something else\n")
    with pytest.raises(ValueError, match="chambers 1 and 2 are 1 mm apart"):
        ej.ChamberPattern(GEOM, [10.0, 11.0], [1, 1])


def _hide_ezdxf(monkeypatch):
    # ``import ezdxf`` raises ImportError when its sys.modules entry is None
    monkeypatch.setitem(sys.modules, "ezdxf", None)
    monkeypatch.setitem(sys.modules, "ezdxf.units", None)


def test_write_without_ezdxf_refuses_dxf_before_writing(tmp_path, monkeypatch):
    _hide_ezdxf(monkeypatch)
    # a hand-made pattern (no layout to place: quick), 4 mm pitch within the 2 mm end walls
    pattern = ej.ChamberPattern(GEOM, np.array([5.0, 9.0, 30.0, 50.0]), np.array([1, 1, -1, 1]))
    with pytest.raises(ImportError, match="writing DXF needs the 'ezdxf' package"):
        pattern.write(tmp_path / "all")
    assert not (tmp_path / "all").exists()  # nothing half written
    paths = pattern.write(tmp_path / "two", kinds=("csv", "svg"))
    assert sorted(p.name for p in paths.values()) == ["chambers.csv", "chambers.svg"]
    assert sorted(p.name for p in (tmp_path / "two").iterdir()) == ["chambers.csv", "chambers.svg"]
    with pytest.raises(ValueError, match="kinds must be among"):
        pattern.write(tmp_path / "x", kinds=("pdf",))


def test_scene_writing_dxf_without_ezdxf_is_a_scene_error(tmp_path, monkeypatch):
    # exit 2 and one line naming [fabrication] write, before any design is computed
    import contextlib
    import io

    from efn_jax.cli import main

    _hide_ezdxf(monkeypatch)
    scene = tmp_path / "s.toml"
    scene.write_text(
        "[actuator]\npreset = 'gamus2018'\n[fluid]\nname = 'water'\n"
        "[layout]\nkind = 'mode_isolating'\nmode = 2\n"
        "[solver]\nbeam = 'euler-bernoulli'\nn_modes = 4\nn_pressure_modes = 8\n"
        "[design]\nobjective = 'isolate'\nmode = 2\nregime = 'inviscid'\nband = [0.0, 91.0]\n"
        "parametrisation = 'fixed'\nverify = false\nfigures = false\n"
        "[fabrication]\nn_chambers = 10\n"
    )
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["design", str(scene), "--out", str(tmp_path / "o")])
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, (code, lines)
    assert "[fabrication] write: 'dxf' needs the 'ezdxf' package" in lines[0]
    assert "write = ['csv', 'svg']" in lines[0]
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())

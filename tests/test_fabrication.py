"""From Φ(X) to a chamber pattern: placement, walls, round trip, drawings (efn_jax._design._fabrication).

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
from efn_jax._design._placement import _isotonic, project_centres, project_centres_jax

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


def _written(pattern, folder, kind):
    """The one file of ``kind`` that :func:`efn_jax.write_chamber_pattern` writes."""
    return ej.write_chamber_pattern(pattern, folder, kinds=(kind,))[kind]


def test_isotonic_regression_against_brute_force():
    y = np.array([3.0, 1.0, 2.0, 0.5, 4.0, 3.5])
    fit = _isotonic(y)
    assert np.all(np.diff(fit) >= 0)
    # pool-adjacent-violators: blocks {3, 1, 2, 0.5} → 1.625, {4, 3.5} → 3.75
    np.testing.assert_allclose(fit, [1.625] * 4 + [3.75] * 2, rtol=1e-15)


def test_traced_projection_is_the_placement_projection():
    # Refinement projects inside the compiled step (project_centres_jax); the placement
    # projects in numpy. Same blocks merged in the same order by the same formula, on random
    # crowded targets (every pass of the pool-adjacent-violators runs, and the end walls
    # clip): the same centres to 1e-13 mm (XLA may fuse the pooled mean's product and sum
    # into one rounding: a few ulp of 60 mm, ~1e-14), and the walls hold exactly.
    import jax

    rng = np.random.default_rng(3)
    traced = jax.jit(lambda t: project_centres_jax(t, GEOM))
    for n in (1, 2, 5, 14):
        for _ in range(5):
            target = np.sort(rng.uniform(-5.0, GEOM.L_mm + 5.0, n)) + rng.normal(0, 3.0, n)
            expected = project_centres(target, GEOM)
            got = np.asarray(traced(jnp.asarray(target)))
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13)
            assert np.all(got[1:] >= got[:-1] + GEOM.pitch_mm) and got[0] >= GEOM.bounds_mm[0]


@pytest.mark.slow
def test_round_trip_gives_the_reported_leakage_and_stroke(tmp_path, built):
    pattern, loss = built
    back = ej.read_chamber_table(_written(pattern, tmp_path, "csv"))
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
    root = ET.parse(_written(pattern, tmp_path, "svg")).getroot()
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
    doc = ezdxf.readfile(_written(pattern, tmp_path, "dxf"))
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
        ej.write_chamber_pattern(pattern, tmp_path / "all")
    assert not (tmp_path / "all").exists()  # nothing half written
    paths = ej.write_chamber_pattern(pattern, tmp_path / "two", kinds=("csv", "svg"))
    assert sorted(p.name for p in paths.values()) == ["chambers.csv", "chambers.svg"]
    assert sorted(p.name for p in (tmp_path / "two").iterdir()) == ["chambers.csv", "chambers.svg"]
    with pytest.raises(ValueError, match="kinds must be among"):
        ej.write_chamber_pattern(pattern, tmp_path / "x", kinds=("pdf",))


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


# -- several networks on one beam -----------------------------------------------------------
# Ψ₁'' and Ψ₂'' (their own scale: max|Φ| = 2), both at the clamp's end: their joint density
# Σ|Φ_i| = 4 exceeds Φ_max = 1/(p φ*) = 1.667 there, so joint_budget scales both down.
NET_LAYOUTS = (ej.ModeIsolating(1), ej.ModeIsolating(2))


@pytest.mark.slow
def test_joint_budget_scales_to_the_shared_density_bound():
    budget = ej.joint_budget(NET_LAYOUTS, GEOM)
    # Independent: ∫|Φ_i| and max Σ|Φ_i| from Ψ_n'' on a 200001-point grid (trapezoid; the
    # peak is at the clamp, Ψ_n''(0) = 2 (normalised), grid error ≤ 1e-8 relative).
    X = np.linspace(0.0, 1.0, 200001)
    phis = [np.asarray(lay(jnp.asarray(X))) for lay in NET_LAYOUTS]
    own = [GEOM.phi_star * GEOM.L_mm * 1e-3 * np.trapezoid(np.abs(p), X) for p in phis]
    np.testing.assert_allclose(budget["own"], own, rtol=1e-6)
    peak = np.max(np.abs(phis[0]) + np.abs(phis[1]))
    assert budget["joint_peak_density"] == pytest.approx(peak, rel=1e-8)
    scale = min(1.0, GEOM.phi_max / peak, GEOM.max_chambers / sum(own))
    assert budget["scale"] == pytest.approx(scale, rel=1e-6) and scale < 1
    assert budget["n_chambers"] == [round(scale * o) for o in own]
    assert sum(budget["n_chambers"]) <= GEOM.max_chambers


def _joint():
    return ej.joint_chamber_pattern(NET_LAYOUTS, GEOM, [5, 6])


# A hand-made two-network pattern (no layout to place: quick), 4 mm pitch, interleaved.
HAND = ej.ChamberPattern(
    GEOM,
    np.array([4.0, 8.0, 12.0, 17.0, 25.0, 31.0, 40.0, 52.0]),
    np.array([1, 1, -1, 1, -1, 1, 1, -1]),
    network=np.array([1, 2, 1, 2, 2, 1, 2, 1]),
)


@pytest.mark.slow
def test_joint_pattern_interleaves_with_walls_between_any_two_chambers():
    pattern = _joint()
    assert pattern.n_networks == 2 and pattern.n_chambers == 11
    assert [int(np.sum(pattern.network == k)) for k in (1, 2)] == [5, 6]
    # the walls hold between every pair of neighbours, whatever their networks
    assert np.min(np.diff(pattern.x_mm)) >= GEOM.pitch_mm - 1e-9
    lo, hi = GEOM.bounds_mm
    assert lo - 1e-9 <= pattern.x_mm.min() and pattern.x_mm.max() <= hi + 1e-9
    # the networks really interleave (labels change along the beam more than once)
    assert np.sum(np.diff(pattern.network) != 0) >= 2
    # before the walls: each network's chambers at its own quantiles, with its own sides
    # (the one-network placement of chamber_pattern is that network's targets)
    target = pattern.x_mm - pattern.displacement_mm
    for k, (lay, n) in enumerate(zip(NET_LAYOUTS, (5, 6)), start=1):
        alone = ej.chamber_pattern(lay, dataclasses_replace_wall(GEOM), n_chambers=n)
        np.testing.assert_allclose(target[pattern.network == k], alone.x_mm, atol=1e-9)
        np.testing.assert_array_equal(pattern.side[pattern.network == k], alone.side)
    # the wall projection is the least-squares one over all chambers together: no worse than
    # SLSQP on the same targets (independent solver)
    from scipy.optimize import minimize

    p, n = GEOM.pitch_mm, pattern.n_chambers
    cons = [{"type": "ineq", "fun": lambda x, i=i: x[i + 1] - x[i] - p} for i in range(n - 1)]
    ref = minimize(
        lambda x: np.sum((x - target) ** 2),
        np.linspace(lo, hi, n),
        jac=lambda x: 2 * (x - target),
        bounds=[(lo, hi)] * n,
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 500},
    )
    assert np.sum((pattern.x_mm - target) ** 2) <= ref.fun * (1 + 1e-9) + 1e-12


def dataclasses_replace_wall(geometry):
    # A wall so thin that no chamber moves: the one-network quantile positions themselves.
    import dataclasses

    return dataclasses.replace(geometry, min_wall_mm=1e-6, chamber_width_mm=1e-6)


def test_joint_table_has_a_network_column_and_reads_back(tmp_path):
    pattern = HAND
    path = _written(pattern, tmp_path, "csv")
    text = path.read_text()
    assert "index,x_mm,x_start_mm,x_end_mm,side,network" in text
    back = ej.read_chamber_table(path)
    np.testing.assert_array_equal(back.x_mm, pattern.x_mm)
    np.testing.assert_array_equal(back.network, pattern.network)
    np.testing.assert_array_equal(back.side, pattern.side)
    # per network, the identical buildable layout (values and edges bit for bit)
    for k in (1, 2):
        a, b = back.layout(network=k), pattern.layout(network=k)
        assert a.edges == b.edges and np.array_equal(np.asarray(a.values), np.asarray(b.values))
    with pytest.raises(ValueError, match="holds 2 networks: give layout"):
        pattern.layout()
    with pytest.raises(ValueError, match="network must be in"):
        pattern.of_network(3)
    with pytest.raises(ValueError, match=r"networks \[2\] own no chamber"):
        ej.ChamberPattern(GEOM, [5.0, 9.0], [1, 1], network=[1, 3])
    with pytest.raises(ValueError, match=r"n_chambers = \[8, 7\] \(total 15\) does not fit"):
        ej.joint_chamber_pattern(NET_LAYOUTS, GEOM, [8, 7])
    with pytest.raises(ValueError, match=r"n_chambers\[1\] must be an integer >= 1"):
        ej.joint_chamber_pattern(NET_LAYOUTS, GEOM, [5, 0])


def test_joint_drawings_label_every_network(tmp_path):
    ezdxf = pytest.importorskip("ezdxf")
    pattern = HAND
    root = ET.parse(_written(pattern, tmp_path, "svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    rects = root.findall(".//s:g[@id='chambers']/s:rect", ns)
    assert [int(r.get("data-network")) for r in rects] == pattern.network.tolist()
    assert root.find(".//s:path[@id='channel-2']", ns) is not None
    msp = ezdxf.readfile(_written(pattern, tmp_path, "dxf")).modelspace()
    for k in (1, 2):
        rows = [
            e
            for side in ("NEAR", "FAR")
            for e in msp.query(f"LWPOLYLINE[layer=='NETWORK{k}_{side}']")
        ]
        centres = sorted(np.mean([p[0] for p in e.get_points()]) for e in rows)
        np.testing.assert_allclose(centres, pattern.x_mm[pattern.network == k], atol=1e-9)
        assert len(msp.query(f"LWPOLYLINE[layer=='NETWORK{k}_CHANNEL']")) == 1


@pytest.mark.slow
def test_joint_built_network_static_tip_closed_form_and_in_time():
    # Each network's built layout is its own chambers only: its static tip is the box-chamber
    # closed form Σ s_i (1 − X_i)/(φ* L) over its chambers, and an lti step response of that
    # network settles there (ζ = 0.3, T = 150: e^{−45}).
    pattern = _joint()
    k = 2
    mine = pattern.network == k
    model = eqx.tree_at(lambda m: m.layout, BASE, pattern.layout(network=k))
    X = pattern.x_mm[mine] / GEOM.L_mm
    expected = -np.sum(pattern.side[mine] * (1.0 - X)) / (GEOM.phi_star * GEOM.L_mm * 1e-3)
    assert float(model.static_deflection(1.0)) == pytest.approx(expected, rel=1e-12)
    r = ej.response(model, ej.Step(1.0), jnp.asarray([0.0, 75.0, 150.0]), method="lti")
    assert float(r.tip[-1]) == pytest.approx(expected, rel=1e-9)


# -- fabrication-aware refinement of the chamber positions ----------------------------------
VISCOUS = ej.Model(tau=1e-2, zeta=0.11, gain=1.0, length_ratio=0.05, n_modes=4, n_pressure_modes=8)


@pytest.mark.slow
def test_refined_chambers_keep_a_peak_bound_by_exact_gradients():
    from efn_jax._design._chamber_layouts import ChamberLayout

    # 12 chambers of a smooth two-signed layout on the small beam, the FRF objective of study
    # 8a (|H(ω₂)| up, the other resonances below 0.3 of it) on a τ = 1e-2 model.
    layout = ej.Chebyshev([0.4, 0.9, -0.5])
    pattern = ej.chamber_pattern(layout, GEOM, n_chambers=12)
    peak = ej.PeakAt(float(ej.cantilever_eigenvalues(2)[1]) ** 2, bound=0.3).check(VISCOUS)
    # 1) the differentiable chamber layout is the pattern's own Segments layout: the same
    #    |H| at ν* and the resonances (two quadratures: traced chamber panels vs static edges)
    seg = eqx.tree_at(lambda m: m.layout, VISCOUS, pattern.layout())
    cham = eqx.tree_at(lambda m: m.layout, VISCOUS, ChamberLayout.of(pattern))
    np.testing.assert_allclose(
        np.asarray(peak.amplitudes(cham)), np.asarray(peak.amplitudes(seg)), rtol=1e-11
    )
    # 2) its gradient in a chamber centre against a central difference (h = 1e-5 mm: the
    #    objective is smooth in the centres while no edge crosses another; error O(h²))
    import jax

    def f(x_mm):
        return peak(eqx.tree_at(lambda m: m.layout.centres, cham, x_mm / GEOM.L_mm))

    x = jnp.asarray(pattern.x_mm)
    g = jax.grad(f)(x)
    e = jnp.zeros_like(x).at[5].set(1e-5)
    assert float(g[5]) == pytest.approx(float((f(x + e) - f(x - e)) / 2e-5), rel=1e-5)
    # 3) refinement: the objective falls, the walls hold, sides and count are kept
    refined, info = ej.refine_pattern(peak, VISCOUS, pattern, steps=8)
    assert info["objective_final"] < info["objective_initial"] == pytest.approx(float(f(x)))
    assert np.min(np.diff(refined.x_mm)) >= GEOM.pitch_mm - 1e-9
    np.testing.assert_array_equal(refined.side, pattern.side)
    built = eqx.tree_at(lambda m: m.layout, VISCOUS, refined.layout())
    assert float(peak(built)) == pytest.approx(info["objective_final"], rel=1e-10)
    with pytest.raises(ValueError, match="steps must be an integer >= 0"):
        ej.refine_pattern(peak, VISCOUS, pattern, steps=-1)

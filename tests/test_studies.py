"""Design studies from scene files (issue 14): fronts, networks, FRF shaping, drawings.

Every scene kind runs in process through the CLI (``efn_jax.cli.main``) at tiny sizes, and
what it wrote is checked against an independent evaluation:

* a front's points: the layouts rebuilt from ``front_layouts.json`` give the CSV's leakage and
  stroke (:meth:`efn_jax.Isolate.leakage`, :func:`efn_jax.stroke_fraction`) to 1e-12; the
  stroke again from the settled tip of an lti step response (``ej.response``), the leakage
  again from an lti bump response (the summary's time-domain check, within 1 %); a resumed
  front (its checkpoint cut after one point) writes the same bytes as the uninterrupted one;
* a chamber table read back (:func:`efn_jax.read_chamber_table`) gives the layout whose
  leakage and static tip the summary reports, to 1e-12; the SVG and DXF list the same
  chambers; the built layout's lti step response settles at the reported tip;
* each network's cross-leakage recomputed from its layout with :func:`efn_jax.leakage`;
* an FRF objective's numbers recomputed with :func:`efn_jax.frf`, and |H(ν*)| against an lti
  sine response.

The runs compile their own optimisers (tens of seconds each on two shared cores), so they are
marked slow; the quick checks of the scene schema are in ``test_bad_inputs.py``.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax.cli import main

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "design").glob("0[5-8]_*.toml"))

FRONT = """\
[model]
tau = 0.1
zeta = 0.11
[solver]
n_modes = 4
n_pressure_modes = 8
[design]
objective = "isolate"
mode = 2
regime = "viscous"
parametrisation = "bounded_chebyshev"
degree = 4
verify = true
[front]
# report_at left out: its default is the floors among 0.1, 0.3 and 1
floors = [1.0, 0.1]
taus = [0.1]
steps = 10
rounds = 2
"""

FABRICATE = """\
[actuator]
preset = "gamus2018"
[fluid]
name = "water"
tau_source = "paper"
[layout]
kind = "mode_isolating"
mode = 2
[solver]
beam = "euler-bernoulli"
n_modes = 4
n_pressure_modes = 8
[design]
objective = "isolate"
mode = 2
regime = "inviscid"
band = [0.0, 91.0]
parametrisation = "fixed"
verify = true
[fabrication]
n_chambers = 25
"""

NETWORKS = """\
[actuator]
preset = "gamus2018"
[fluid]
name = "water"
tau_source = "paper"
[solver]
beam = "euler-bernoulli"
n_modes = 4
n_pressure_modes = 8
[design]
objective = "isolate"
regime = "inviscid"
band = [0.0, 91.0]
degree = 4
steps = 12
verify = true
figures = false
[[network]]
mode = 1
inlet = { kind = "step" }
[[network]]
mode = 2
side = "far"
tau = 1.0e-5
inlet = { kind = "sine", amplitude = 0.5, frequency = 22.0 }
[fabrication]
min_wall_mm = 2.0
"""

PEAK = """\
[model]
tau = 1.0e-2
zeta = 0.11
[solver]
n_modes = 4
n_pressure_modes = 8
[design]
objective = "peak_at"
mode = 2
resonance_bound = 0.1
parametrisation = "bounded_chebyshev"
degree = 4
steps = 12
verify = true
figures = false
"""


def design(scene: Path, out: Path, *extra) -> dict:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["design", str(scene), "--out", str(out), *map(str, extra)])
    assert code == 0, err.getvalue()
    return json.loads((out / "summary.json").read_text())


def _write(folder: Path, text: str, name: str = "s.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_every_study_scene_is_valid():
    # The scene files of design/ 05–08 pass the schema and the cross-table checks (quick:
    # nothing is built).
    from efn_jax._app._runs import _scene, _studies

    kinds, builds = {}, {}
    for path in STUDIES:
        data, source, base = _scene.read_scene(path)
        tables = _scene.validate(data, source, base)
        spec = tables.pop("design")
        _studies.check_study(tables, spec, source)
        kinds[path.stem] = "front" if "front" in tables else "network" in tables
        builds[path.stem] = "fabrication" in tables
    assert kinds["05_stroke_front"] == "front" and kinds["06_two_networks"] is True
    assert len(kinds) == 7
    # every study writes its chamber tables and drawings (the two networks: one joint pattern)
    assert all(builds.values()), builds


@pytest.mark.slow
def test_every_study_scene_loads():
    # ... and build their objects (models, objectives, parametrisations; no optimisation).
    from efn_jax._app._runs import load_study

    kinds = {p.stem: load_study(p).kind for p in STUDIES}
    assert kinds["05_stroke_front"] == "front" and kinds["06_two_networks"] == "networks"
    assert kinds["07_fabricate_psi2"] == "design" and kinds["08_peak_at_omega2"] == "design"
    assert len(kinds) == 7


@pytest.mark.slow
def test_front_scene_points_reevaluate_and_resume(tmp_path):
    scene = _write(tmp_path, FRONT)
    out = tmp_path / "front"
    s = design(scene, out)
    rows = list(csv.DictReader((out / "front.csv").open()))
    assert [float(r["floor"]) for r in rows] == [1.0, 0.1]
    assert s["report_at"] == [0.1, 1.0]  # the default
    saved = json.loads((out / "front_layouts.json").read_text())["tau=0.1"]
    base = ej.Model(tau=0.1, zeta=0.11, n_modes=4, n_pressure_modes=8)
    iso = ej.Isolate(2).check(base)
    param = ej.BoundedChebyshev(4, phi_max=s["phi_max"], level=1.0)
    # Ψ₂'' re-derived: I₂[sΨ₂''](1) = sΨ₂(1), so its stroke fraction is linear in the scale s
    # and its leakage (τ fixed) is not; at the density bound max|sΨ₂''| = Φ_max.
    x = jnp.linspace(0.0, 1.0, 20001)
    peak = float(jnp.max(jnp.abs(ej.mode_shape(x, 2, derivative=2)[:, -1])))
    unit = eqx.tree_at(lambda m: m.layout, base, ej.ModeIsolating(2, 1.0))
    f_unit = float(ej.stroke_fraction(unit))  # the stroke of s = 1
    ref = s["fronts"]["tau=0.1"]["mode_isolating_reference"]
    assert ref["max_stroke"] == pytest.approx(abs(f_unit) * s["phi_max"] / peak, rel=1e-9)
    for row, layout in zip(rows, saved):
        model = eqx.tree_at(lambda m: m.layout, base, param.constrain(layout["coefficients"]))
        leak, stroke = float(iso.leakage(model)), float(ej.stroke_fraction(model))
        assert abs(leak - float(row["leakage"])) <= 1e-12 * leak
        assert abs(stroke - float(row["stroke_fraction"])) <= 1e-12
        # an independent path: the settled tip of an lti step response (ζT = 33)
        r = ej.response(model, ej.Step(1.0), jnp.asarray([0.0, 300.0]), method="lti")
        assert float(r.tip[-1]) / -0.5 == pytest.approx(stroke, rel=1e-9)
        report = s["fronts"]["tau=0.1"]["report"][f"{float(row['floor']):g}"]
        assert report["design_floor"] == float(row["floor"])  # a monotone front: its own
        check = report["time_domain"]["leakage"]
        assert check["time"] == pytest.approx(leak, rel=1e-2), check
        # Ψ₂'' at this design's stroke (within |sΨ₂''| ≤ Φ_max), evaluated on its own model:
        # scale-free leakage to 1e-12 (the reference's scale is another one)
        scale = stroke / f_unit
        psi = eqx.tree_at(lambda m: m.layout, base, ej.ModeIsolating(2, scale))
        assert float(ej.stroke_fraction(psi)) == pytest.approx(stroke, rel=1e-12)
        if abs(scale) * peak <= s["phi_max"]:
            L_psi = float(iso.leakage(psi))
            assert report["psi_at_equal_stroke"] == pytest.approx(L_psi, rel=1e-12)
            assert report["psi_over_design"] == pytest.approx(L_psi / leak, rel=1e-12)
        else:  # Ψ₂'' cannot reach this stroke under the bound: no comparison
            assert report["psi_at_equal_stroke"] is None and "psi_over_design" not in report
    assert [
        r["psi_at_equal_stroke"] is None for r in s["fronts"]["tau=0.1"]["report"].values()
    ] == [
        False,
        True,
    ]
    # less stroke asked, less leakage; the key numbers are the rows (the envelope)
    assert float(rows[1]["leakage"]) < float(rows[0]["leakage"])
    assert [float(r["envelope_leakage"]) for r in rows] == [float(r["leakage"]) for r in rows]
    numbers = s["key_numbers"]["leakage_at_stroke"]["tau=0.1"]
    assert numbers["0.1"] == float(rows[1]["leakage"]) and numbers["1"] == float(rows[0]["leakage"])
    assert (out / "front.png").stat().st_size > 1000
    # Resume after a kill that left one point in the checkpoint: the same front, byte for byte.
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    record = json.loads((cut / "front_checkpoint.json").read_text())
    record["fronts"]["tau=0.1"] = record["fronts"]["tau=0.1"][:1]
    (cut / "front_checkpoint.json").write_text(json.dumps(record))
    design(scene, cut, "--resume", "--set", "design.verify=false")
    assert (cut / "front.csv").read_bytes() == (out / "front.csv").read_bytes()
    assert (cut / "front_layouts.json").read_bytes() == (out / "front_layouts.json").read_bytes()


@pytest.mark.slow
def test_fabrication_scene_round_trip_and_drawings(tmp_path):
    ezdxf = pytest.importorskip("ezdxf")
    scene = _write(tmp_path, FABRICATE)
    out = tmp_path / "fab"
    s = design(scene, out)
    built = s["fabrication"][0]
    assert built["files"] == ["chambers.csv", "chambers.svg", "chambers.dxf"]
    pattern = ej.read_chamber_table(out / "chambers.csv")
    assert pattern.n_chambers == 25 and pattern.summary()["side_changes"] == 1
    act = ej.Actuator.gamus2018()
    # Ψ₂'' isolates exactly only on the Euler–Bernoulli beam, which the scene asks for; the
    # summary records the basis, and the independent re-evaluation uses it.
    assert s["beam"] == "euler-bernoulli" and "rotary_inertia" not in s
    base = ej.Model.from_actuator(
        act, "water", tau_source="paper", n_modes=4, n_pressure_modes=8, beam=s["beam"]
    )
    model = eqx.tree_at(lambda m: m.layout, base, pattern.layout())
    leak = ej.leakage(model, 2, band=(0.0, 91.0), inviscid=True)
    reported = built["loss"]["buildable"]
    assert abs(leak - reported["leakage"]) <= 1e-12 * reported["leakage"]
    tip = float(model.static_deflection(1.0))
    assert abs(tip - reported["static_tip"]) <= 1e-12 * abs(tip)
    assert built["round_trip"] == {"static_tip_difference": 0.0, "leakage_difference": 0.0}
    # where the design leaves linear theory (per unit pressure): the channel strain
    # A_P p/E = 0.25 does not depend on the layout (p = 0.25 E/A_P = 0.515 bar)
    reach = s["linear_range"]["pressure_pa"]
    assert reach["area_strain"] == pytest.approx(0.25 * float(act.E) / float(act.A_P), rel=1e-12)
    assert s["linear_range"]["first_pressure_pa"] == min(v for v in reach.values() if v)
    # the same pattern as the library builds from Ψ₂'' directly (25 chambers, 2 mm walls)
    direct = ej.chamber_pattern(ej.ModeIsolating(2), ej.ChamberGeometry.from_actuator(act), 25)
    np.testing.assert_allclose(pattern.x_mm, direct.x_mm, rtol=0, atol=1e-12)
    # time domain: the built layout settles at the reported static tip
    r = ej.response(model, ej.Step(1.0), jnp.asarray([0.0, 300.0]), method="lti")
    assert float(r.tip[-1]) == pytest.approx(reported["static_tip"], rel=1e-9)
    # the drawings list the same chambers
    ns = {"s": "http://www.w3.org/2000/svg"}
    root = ET.parse(out / "chambers.svg").getroot()
    assert len(root.findall(".//s:g[@id='chambers']/s:rect", ns)) == 25
    doc = ezdxf.readfile(out / "chambers.dxf")
    msp = doc.modelspace()
    rects = list(msp.query("LWPOLYLINE[layer=='CHAMBERS_NEAR']")) + list(
        msp.query("LWPOLYLINE[layer=='CHAMBERS_FAR']")
    )
    centres = sorted(np.mean([p[0] for p in e.get_points()]) for e in rects)
    np.testing.assert_allclose(centres, pattern.x_mm, atol=1e-9)
    key = s["key_numbers"]["fabrication"]["design"]
    assert key["leakage_buildable"] == reported["leakage"] and key["leakage_continuous"] < 1e-20
    # verify = true: the continuous Ψ₂'' and the built design again in time. The time-domain
    # leakage is bump-weighted (Bump(1, 0.1), inviscid): its closed form is recomputed here
    # with ej.Isolate on the read-back layout (1e-12), and the lti bump response must give it
    # within 1e-3 (quadrature in X and Simpson in T; README: 1.1e-5 on the full study).
    timed = built["time_domain"]
    bump = ej.Isolate(2, inviscid=True).check(model)
    assert timed["leakage"]["closed"] == pytest.approx(float(bump.leakage(model)), rel=1e-12)
    assert timed["leakage"]["time"] == pytest.approx(timed["leakage"]["closed"], rel=1e-3)
    assert timed["static_tip_time_domain"] == pytest.approx(reported["static_tip"], rel=1e-9)
    # Ψ₂'' itself isolates mode 2 exactly: its bump leakage in time is round-off sized
    continuous = s["verification"]
    assert continuous["leakage"]["closed"] < 1e-20, continuous
    assert continuous["leakage"]["time"] < 1e-10 * float(bump.leakage(model)) + 1e-12, continuous
    psi = eqx.tree_at(lambda m: m.layout, base, ej.ModeIsolating(2))
    assert continuous["static_tip_time_domain"] == pytest.approx(
        float(psi.static_deflection(1.0)), rel=1e-9
    )


@pytest.mark.slow
def test_networks_scene_cross_leakage_build_and_resume(tmp_path):
    ezdxf = pytest.importorskip("ezdxf")
    scene = _write(tmp_path, NETWORKS)
    out = tmp_path / "nets"
    s = design(scene, out)
    act = ej.Actuator.gamus2018()
    base = ej.Model.from_actuator(
        act, "water", tau_source="paper", n_modes=4, n_pressure_modes=8, beam="euler-bernoulli"
    )
    continuous = []
    for i, (entry, cross) in enumerate(zip(s["networks"], s["cross_leakage"])):
        layout = ej.Chebyshev(entry["layout"]["coefficients"])
        if entry["side"] == "far":
            layout = ej.Chebyshev(-np.asarray(entry["layout"]["coefficients"]))
        model = eqx.tree_at(lambda m: (m.layout, m.tau), base, (layout, jnp.asarray(entry["tau"])))
        assert ej.leakage(model, i + 1, band=(0.0, 91.0), inviscid=True) == pytest.approx(
            cross, rel=1e-10
        )
        assert entry["static_tip"] == pytest.approx(float(model.static_deflection(1.0)), rel=1e-12)
        assert cross < 1e-3
        continuous.append(layout)
    sup = s["superposition"]
    assert sup["max_abs_difference"] <= 1e-3 * sup["scale"], sup
    for check in s["time_domain_leakage"]:
        assert check["relative_difference"] < 5e-2, check
    # [fabrication] with two networks: one interleaved pattern, labelled per network
    built = s["fabrication"][0]
    assert built["files"] == ["chambers.csv", "chambers.svg", "chambers.dxf"]
    geometry = ej.ChamberGeometry.from_actuator(act)
    # the joint budget, recomputed: own budgets φ* L ∫|Φ_i| scaled so that Σ|Φ_i| ≤ Φ_max
    X = np.linspace(0.0, 1.0, 200001)
    phis = [np.asarray(lay(jnp.asarray(X))) for lay in continuous]
    own = [geometry.chambers_per_unit_phi * np.trapezoid(np.abs(p), X) for p in phis]
    scale = min(1.0, geometry.phi_max / np.max(np.abs(phis[0]) + np.abs(phis[1])))
    assert built["budget"]["scale"] == pytest.approx(scale, rel=1e-6)
    pattern = ej.read_chamber_table(out / "chambers.csv")
    counts = [int(np.sum(pattern.network == k)) for k in (1, 2)]
    assert counts == built["budget"]["n_chambers"] == [round(scale * o) for o in own]
    assert np.min(np.diff(pattern.x_mm)) >= geometry.pitch_mm - 1e-9  # walls between any two
    assert np.sum(np.diff(pattern.network) != 0) >= 2  # interleaved
    numbers = s["key_numbers"]["fabrication"]
    for k, (entry, row) in enumerate(zip(s["networks"], built["per_network"]), start=1):
        # the read-back layout of network k: its cross-leakage (ej.leakage) and static tip
        # are the reported buildable ones to 1e-12
        model = eqx.tree_at(
            lambda m: (m.layout, m.tau),
            base,
            (pattern.layout(network=k), jnp.asarray(entry["tau"])),
        )
        leak = ej.leakage(model, k, band=(0.0, 91.0), inviscid=True)
        assert abs(leak - row["buildable"]["leakage"]) <= 1e-12 * leak
        assert numbers["cross_leakage_buildable"][k - 1] == row["buildable"]["leakage"]
        tip = float(model.static_deflection(1.0))
        assert abs(tip - row["buildable"]["static_tip"]) <= 1e-12 * abs(tip)
        # independent: the built network's lti step response settles at that tip, and its bump
        # leakage from an lti response matches the closed form (1e-2)
        timed = built["time_domain"][k - 1]
        assert timed["static_tip_time_domain"] == pytest.approx(tip, rel=1e-9)
        assert timed["leakage"]["time"] == pytest.approx(timed["leakage"]["closed"], rel=1e-2)
    assert numbers["round_trip_max_difference"] == 0.0
    # the drawings: every chamber once, on its network's layer / with its network's label
    msp = ezdxf.readfile(out / "chambers.dxf").modelspace()
    for k in (1, 2):
        rows = list(msp.query(f"LWPOLYLINE[layer=='NETWORK{k}_NEAR']")) + list(
            msp.query(f"LWPOLYLINE[layer=='NETWORK{k}_FAR']")
        )
        centres = sorted(np.mean([p[0] for p in e.get_points()]) for e in rows)
        np.testing.assert_allclose(centres, pattern.x_mm[pattern.network == k], atol=1e-9)
    ns = {"s": "http://www.w3.org/2000/svg"}
    rects = ET.parse(out / "chambers.svg").getroot().findall(".//s:g[@id='chambers']/s:rect", ns)
    assert [int(r.get("data-network")) for r in rects] == pattern.network.tolist()
    # a resume of the finished run takes no step and gives the same layouts
    again = design(scene, out, "--resume", "--set", "design.verify=false")
    assert [n["layout"] for n in again["networks"]] == [n["layout"] for n in s["networks"]]
    assert [n["steps"] for n in again["networks"]] == [n["steps"] for n in s["networks"]]


@pytest.mark.slow
def test_peak_at_scene_against_frf_and_time(tmp_path):
    scene = _write(tmp_path, PEAK)
    out = tmp_path / "peak"
    s = design(scene, out)
    coefficients = json.loads((out / "layout.json").read_text())["coefficients"]
    layout = ej.BoundedChebyshev(4, phi_max=s["phi_max"]).constrain(jnp.asarray(coefficients))
    model = ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8, layout=layout)
    omega = np.asarray(ej.cantilever_eigenvalues(4)) ** 2
    H = np.abs(np.asarray(ej.frf(model, omega).tip))
    final = s["final"]
    assert H[1] == pytest.approx(final["amplitude_at_target"], rel=1e-12)
    assert max(H[[0, 2, 3]]) / H[1] == pytest.approx(final["worst_ratio"], rel=1e-12)
    assert final["amplitude_at_target"] > 2 * s["uniform"]["amplitude_at_target"]
    timed = s["verification"]["points"][0]
    assert timed["relative_difference"] < 1e-2, timed


MATCH = """\
[actuator]
preset = "gamus2018"
[fluid]
name = "water"
tau_source = "paper"
[solver]
n_modes = 4
n_pressure_modes = 8
[design]
objective = "match_magnitude"
band = [0.5, 20.0]
n_frequencies = 12
target_reference = "uniform"
target_nu = [0.5, 2.5, 3.5, 4.5, 40.0]
target_db = [0.0, -3.0, -6.0, -3.0, 0.0]
stroke_floor = 0.8
parametrisation = "bounded_chebyshev"
degree = 4
steps = 10
verify = true
figures = false
[fabrication]
write = ["csv"]
"""


@pytest.mark.slow
def test_match_magnitude_with_stroke_floor_and_drawing(tmp_path):
    scene = _write(tmp_path, MATCH)
    out = tmp_path / "match"
    s = design(scene, out)
    act = ej.Actuator.gamus2018()
    phi_bar = float(act.phi_bar)
    coefficients = json.loads((out / "layout.json").read_text())["coefficients"]
    param = ej.BoundedChebyshev(4, phi_max=s["phi_max"], level=phi_bar)
    layout = param.constrain(jnp.asarray(coefficients))
    # [solver] beam = "auto" on the h/L = 0.06 actuator: the planner chooses Timoshenko, and the
    # summary says so (with r², s²); the independent re-evaluation must use the same basis.
    assert s["beam"] == "timoshenko"
    assert (s["rotary_inertia"], s["shear_flexibility"]) == tuple(act.beam_parameters().values())
    base = ej.Model.from_actuator(
        act, "water", tau_source="paper", n_modes=4, n_pressure_modes=8, beam=s["beam"]
    )
    model = eqx.tree_at(lambda m: m.layout, base, layout)
    # the target, rebuilt: the uniform layout's dB plus the notch, linear between the knots
    nu = np.linspace(0.5, 20.0, 12)
    uniform = eqx.tree_at(lambda m: m.layout, base, ej.Uniform(phi_bar))
    target = 20 * np.log10(np.abs(np.asarray(ej.frf(uniform, nu).tip))) + np.interp(
        nu, [0.5, 2.5, 3.5, 4.5, 40.0], [0.0, -3.0, -6.0, -3.0, 0.0]
    )
    error = 20 * np.log10(np.abs(np.asarray(ej.frf(model, nu).tip))) - target
    rms = float(np.sqrt(np.mean(error**2)))
    assert rms == pytest.approx(s["stroke_floor"]["measure_final"]["rms_error_db"], rel=1e-10)
    assert rms < s["initial"]["rms_error_db"]
    # the floor: the stroke fraction from the static tip, held to about 1/ρ
    stroke = float(model.static_deflection(1.0)) / (-float(base.gain) * phi_bar / 2)
    assert stroke == pytest.approx(s["stroke_floor"]["stroke"], rel=1e-12)
    assert stroke >= 0.8 * (1 - 1e-2)
    # the drawing of the optimised design reads back to the reported static tip
    built = s["fabrication"][0]
    assert built["files"] == ["chambers.csv"] and not (out / "chambers.svg").exists()
    pattern = ej.read_chamber_table(out / "chambers.csv")
    rebuilt = eqx.tree_at(lambda m: m.layout, base, pattern.layout())
    tip = float(rebuilt.static_deflection(1.0))
    assert abs(tip - built["loss"]["buildable"]["static_tip"]) <= 1e-12 * abs(tip)
    # verify = true: the built design settles at that tip in an lti step response (1e-9), and
    # the optimised design's |H| at 4 of the fit's frequencies (ν = 0.5 … 20) is recomputed with
    # ej.frf (1e-12) and matched by lti sine responses to 1e-3 (the e^{−ζT} transient left
    # after T = 9/ζ and the hold; README study 8b: ≤ 1.6e-4)
    assert built["time_domain"]["static_tip_time_domain"] == pytest.approx(tip, rel=1e-9)
    points = s["verification"]["points"]
    assert [p["nu"] for p in points] == pytest.approx(list(nu[[0, 3, 7, 11]]), rel=1e-12)
    for p in points:
        H = abs(complex(np.asarray(ej.frf(model, p["nu"]).tip).reshape(-1)[0]))
        assert p["frf"] == pytest.approx(H, rel=1e-12)
        assert p["relative_difference"] < 1e-3, p


@pytest.mark.slow
def test_peak_at_default_target_is_the_models_own_resonance(tmp_path):
    """``peak_at`` without ``nu_star`` targets ω₂ of the scene's beam: on a Timoshenko model the
    Timoshenko ω₂ (mpmath-checked ``timoshenko_frequencies``; 2.1 % below EB's α₂² = 22.0345)."""
    from efn_jax._app._runs import load_study
    from efn_jax._core._timoshenko import timoshenko_frequencies

    text = PEAK.replace(
        "zeta = 0.11\n", "zeta = 0.11\nrotary_inertia = 3.0e-4\nshear_flexibility = 1.05e-3\n"
    ).replace("[solver]\n", '[solver]\nbeam = "timoshenko"\n')
    study = load_study(_write(tmp_path, text))
    assert isinstance(study.model.beam, ej.Timoshenko)
    omega2 = timoshenko_frequencies(2, 3.0e-4, 1.05e-3)[1]
    assert study.measure.nu_star == pytest.approx(omega2, rel=1e-14)
    assert study.measure.nu_star == pytest.approx(21.56844, rel=1e-6)
    eb = load_study(_write(tmp_path, PEAK, "eb.toml"))
    assert eb.measure.nu_star == pytest.approx(4.6940911329741745**2, rel=1e-14)


NETWORK_LENGTHS = """\
[model]
tau = 0.1
zeta = 0.11
length_ratio = 0.2
[solver]
n_modes = 4
n_pressure_modes = 8
[design]
objective = "isolate"
regime = "viscous"
verify = false
figures = false
[[network]]
mode = 1
layout = { kind = "uniform" }
[[network]]
mode = 2
length_ratio = 3.0
layout = { kind = "mode_isolating", mode = 2 }
"""


@pytest.mark.slow
def test_network_length_ratio_is_its_own_channel_coordinate(tmp_path):
    # [[network]] length_ratio: that network's L/l (its X_f), the other keeps the model's. The
    # viscous (τ = 0.1) leakage depends on X_f through the pressure: each network's reported
    # leakage is recomputed on a fresh single model with its own L/l (1e-12), and the second
    # differs from what the model's L/l would give (so the key is not ignored).
    s = design(_write(tmp_path, NETWORK_LENGTHS), tmp_path / "o")
    assert [n["length_ratio"] for n in s["networks"]] == [0.2, 3.0]
    layouts = [ej.Uniform(1.0), ej.ModeIsolating(2)]
    for entry, layout, ratio in zip(s["networks"], layouts, (0.2, 3.0)):
        model = ej.Model(
            tau=0.1, zeta=0.11, length_ratio=ratio, layout=layout, n_modes=4, n_pressure_modes=8
        )
        iso = ej.Isolate(entry["mode"]).check(model)
        assert entry["report"]["leakage"] == pytest.approx(float(iso.leakage(model)), rel=1e-12)
    shared = ej.Model(
        tau=0.1, zeta=0.11, length_ratio=0.2, layout=layouts[1], n_modes=4, n_pressure_modes=8
    )
    other = float(ej.Isolate(2).check(shared).leakage(shared))
    assert abs(other - s["networks"][1]["report"]["leakage"]) > 1e-3 * other


# -- pinned numbers of the studies' final designs ---------------------------------------------
# design/results/<stem>.json holds each study's final design as its full run wrote it
# (design/collect_results.py: the layout, a front's reported designs, each network's layout,
# the chamber tables). The test re-evaluates each design from scratch on the scene's model and
# compares with the number the README row prints. Tolerance: half a unit in the last printed
# digit (3 significant digits: rel 5e-3; 4 digits: 5e-4); the re-evaluation of a stored design
# is deterministic to ~1e-12, so a failure means the design or the library's numbers changed.
# Paths: leakages by efn_jax.leakage (band) or the Isolate measure (bump), strokes from the
# closed-form static tip (quadrature of the stored layout), |H| by efn_jax.frf at α_n² (and
# |H(ν*)| of study 8a's build from an lti sine response: the time-domain check of its fix),
# rms dB errors from frf against the target rebuilt from the scene's knots; built designs from
# the chamber tables. (The scene tests above check each of these paths in time at tiny sizes;
# here each distinct model size and chamber pattern compiles, so only some builds are pinned.)
RESULTS = ROOT / "design" / "results"

#: stem: {number: (value printed in design/README.md, relative tolerance)}
PINS = {
    "01_isolate_mode2_inviscid": {"leakage": (9.25e-9, 5e-3)},
    "02_eliminate_mode1": {
        "participation_mode": (3.08e-9, 5e-3),
        "stroke_fraction": (0.1978, 5e-4),
    },
    "03_isolate_mode2_tau0p1": {"leakage": (9.64e-4, 5e-3), "stroke_fraction": (-0.0556, 5e-3)},
    "03_isolate_mode2_tau1": {"leakage": (1.24e-3, 5e-3), "stroke_fraction": (-0.00580, 5e-3)},
    "04_segments_mode2_inviscid": {"leakage": (2.14e-3, 5e-3), "stroke_fraction": (0.269, 5e-3)},
    "04_segments_mode2_water": {"leakage": (1.89e-3, 5e-3), "stroke_fraction": (0.280, 5e-3)},
    "06_two_networks": {
        "cross_leakage_1": (8.74e-10, 5e-3),
        "cross_leakage_2": (5.76e-10, 5e-3),
        "built_cross_leakage_1": (1.02e-3, 5e-3),
        "built_cross_leakage_2": (5.44e-3, 5e-3),
        "built_stroke_1": (0.567, 5e-3),
        "built_stroke_2": (0.0580, 5e-3),
    },
    "07_fabricate_psi2": {"built_leakage": (3.66e-4, 5e-3), "built_stroke": (-0.236, 5e-3)},
    "05_stroke_front": {
        "leakage_0.01_1": (0.168, 5e-3),
        "leakage_0.01_0.3": (8.10e-4, 5e-3),
        "leakage_0.01_0.1": (2.97e-4, 5e-3),
        "leakage_0.1_1": (0.315, 5e-3),
        "leakage_0.1_0.3": (7.37e-3, 5e-3),
        "leakage_0.1_0.1": (2.32e-3, 5e-3),
        "leakage_1_1": (2.16, 5e-3),
        "leakage_1_0.3": (0.120, 5e-3),
        "leakage_1_0.1": (1.12e-2, 5e-3),
        "built_leakage_0.01_0.3": (1.39e-3, 5e-3),
        "built_stroke_0.01_0.3": (0.321, 5e-3),
    },
    "06_front_mode1": {
        "leakage_0.01_1": (4.16e-4, 5e-3),
        "leakage_0.01_1.3": (4.98e-4, 5e-3),
        "leakage_0.01_1.6": (1.74e-2, 5e-3),
        "stroke_0.01_1.6": (1.59, 5e-3),
        "built_leakage_0.01_1": (1.56e-3, 5e-3),
        "built_stroke_0.01_1": (0.970, 5e-3),
    },
    "07_fabricate_stroke30": {
        "leakage_0.01_0.3": (8.09e-4, 5e-3),
        "stroke_0.01_0.3": (0.300, 5e-3),
        "built_leakage_0.01_0.3": (1.51e-3, 5e-3),
        "built_stroke_0.01_0.3": (0.346, 5e-3),
    },
    "08_peak_at_omega2": {
        "amplitude": (915.0, 5e-3),
        "worst_ratio": (0.0998, 5e-3),
        "built_amplitude": (892.0, 5e-3),
        "built_worst_ratio": (0.0980, 5e-3),
        "built_amplitude_time": (892.0, 5e-3),
    },
    "08_match_notch": {
        "rms_db": (1.44, 5e-3),
        "built_rms_db": (2.44, 5e-3),
        "built_stroke": (0.861, 5e-3),
    },
}


def _static_stroke(model, reference):
    # the static tip −K I₂[Φ](1) (the model's quadrature of the layout: for chambers, exact on
    # each footprint) over the uniform layout's −K Φ_ref/2
    return float(model.static_deflection(1.0)) / (-float(model.gain) * reference * 0.5)


def _reevaluate(stem: str, wanted) -> dict:
    from efn_jax._app._runs import load_study
    from efn_jax._app._studies import sine_amplitude

    study = load_study(ROOT / "design" / f"{stem}.toml")
    stored = json.loads((RESULTS / f"{stem}.json").read_text())
    spec, base, ref = study.spec, study.model, study.reference
    at = lambda layout, model=base: eqx.tree_at(lambda m: m.layout, model, layout)
    tables = [ej.read_chamber_table(text) for text in stored["chambers"].values()]
    out: dict = {}
    if study.kind == "networks":
        for k, net in enumerate(stored["networks"], start=1):
            sign = -1.0 if net["side"] == "far" else 1.0
            model = at(ej.Chebyshev(sign * np.asarray(net["layout"]["coefficients"])))
            band = tuple(spec["band"])
            out[f"cross_leakage_{k}"] = ej.leakage(model, net["mode"], band=band, inviscid=True)
            built = at(tables[0].layout(network=k))
            out[f"built_cross_leakage_{k}"] = ej.leakage(
                built, net["mode"], band=band, inviscid=True
            )
            out[f"built_stroke_{k}"] = _static_stroke(built, ref)
        return out
    if study.kind == "front":  # each reported design (τ, floor) and its build, as pinned
        iso = ej.Isolate(spec["mode"]).check(base)  # one measure: its compiled form is reused
        for label, points in stored["front_layouts"].items():
            tau = float(label.split("=")[1])
            on = eqx.tree_at(lambda m: m.tau, base, jnp.asarray(tau))
            for p in points:
                sfx = f"{tau:g}_{p['floor']:g}"
                if not any(name.endswith("_" + sfx) for name in wanted):
                    continue
                model = at(study.parametrisation.constrain(jnp.asarray(p["coefficients"])), on)
                name = f"chambers_tau{tau:g}_floor{p['floor']:g}.csv"
                built = at(ej.read_chamber_table(stored["chambers"][name]).layout(), on)
                for key, m, what in (
                    ("leakage", model, "leakage"),
                    ("stroke", model, "stroke"),
                    ("built_leakage", built, "leakage"),
                    ("built_stroke", built, "stroke"),
                ):
                    if f"{key}_{sfx}" in wanted:
                        value = iso.leakage(m) if what == "leakage" else _static_stroke(m, ref)
                        out[f"{key}_{sfx}"] = float(value)
        return out
    if "layout" not in stored:  # parametrisation = "fixed": the scene's own [layout]
        model = base
    elif stored["layout"]["parametrisation"] in ("chebyshev", "bounded_chebyshev"):
        model = at(study.parametrisation.constrain(jnp.asarray(stored["layout"]["coefficients"])))
    elif stored["layout"]["parametrisation"] == "segments":
        c = stored["layout"]
        model = at(ej.Segments(np.asarray(c["counts"], float) / c["c_ref"]))
    else:
        raise AssertionError(stored["layout"])
    built = at(tables[0].layout()) if tables else None
    objective = spec["objective"]
    if objective == "isolate":
        k = spec["mode"]
        if spec["band"] is not None:
            band = tuple(spec["band"])
            leak = lambda m: ej.leakage(m, k, band=band, inviscid=spec["regime"] == "inviscid")
        else:
            leak = lambda m: float(ej.Isolate(k).check(m).leakage(m))
        out["leakage"] = leak(model)
        out["stroke_fraction"] = float(ej.stroke_fraction(model))
        out["stroke"] = _static_stroke(model, ref)
        if built is not None:
            out["built_leakage"] = leak(built)
            out["built_stroke"] = _static_stroke(built, ref)
    elif objective == "eliminate":
        report = study.measure.report(model)
        out["participation_mode"] = report["participation_mode"]
        out["stroke_fraction"] = report["stroke_fraction"]
    elif objective == "peak_at":
        omega = np.asarray(ej.cantilever_eigenvalues(base.n_modes)) ** 2
        for name, m in (("", model), ("built_", built)):
            H = np.abs(np.asarray(ej.frf(m, omega).tip))
            out[name + "amplitude"] = H[1]
            out[name + "worst_ratio"] = float(np.max(np.delete(H, 1)) / H[1])
        out["built_amplitude_time"] = sine_amplitude(built, float(omega[1]))
    else:  # match_magnitude: the target rebuilt from the scene's knots and the uniform FRF
        nu = np.linspace(*spec["band"], spec["n_frequencies"])
        uniform = at(ej.Uniform(ref))
        target = 20 * np.log10(np.abs(np.asarray(ej.frf(uniform, nu).tip))) + np.interp(
            nu, spec["target_nu"], spec["target_db"]
        )
        for name, m in (("", model), ("built_", built)):
            error = 20 * np.log10(np.abs(np.asarray(ej.frf(m, nu).tip))) - target
            out[name + "rms_db"] = float(np.sqrt(np.mean(error**2)))
        out["built_stroke"] = _static_stroke(built, ref)
    return out


def test_every_pinned_study_has_its_stored_design():
    # quick: a pin without a stored design (or the reverse) is a mistake
    assert sorted(p.stem for p in RESULTS.glob("*.json")) == sorted(PINS)
    for stem in PINS:
        assert (ROOT / "design" / f"{stem}.toml").is_file(), stem


@pytest.mark.slow
@pytest.mark.parametrize("stem", sorted(PINS))
def test_study_pins(stem):
    numbers = _reevaluate(stem, PINS[stem])
    for name, (pinned, rel) in PINS[stem].items():
        assert numbers[name] == pytest.approx(pinned, rel=rel), (name, numbers[name])


def test_headline_warns_when_a_build_misses_its_bound():
    # quick: the CLI's lines for a built peak_at design that misses its bound (study 8a before
    # refinement: 0.0998 → 0.157) say so, with the numbers
    from efn_jax._app._studies import headline

    row = {
        "n_chambers": 45,
        "objective_continuous": -2.96,
        "objective_buildable": 1.69,
        "worst_ratio_continuous": 0.0998,
        "worst_ratio_buildable": 0.157,
        "warning": "the built design design violates the resonance bound: worst other "
        "resonance 0.1569 of |H(ν*)| > 0.1",
    }
    lines = headline({"kind": "design", "key_numbers": {"fabrication": {"design": row}}})
    assert "worst other resonance 0.0998 → 0.157 of |H(ν*)|" in lines[0]
    assert lines[1] == "  WARNING: " + row["warning"]

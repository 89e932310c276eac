"""Study 7: from Φ(X) to a drawing — the chamber pattern of two designs for the Table I beam.

(a) Ψ₂'' (the inviscid mode-2 isolator) and (b) the stroke-aware τ = 1e-2 design at a 30 %
stroke floor (traced here as in study 5, Table I Φ_max). Each is turned into chambers (25 for
Ψ₂'', the actuator's own count; the design's own budget for (b)) with 2 mm walls, written as
chambers.csv / .svg / .dxf, read back, and its leakage and stroke re-evaluated from the table
and in time (lti bump projection; lti step).

    PYTHONPATH=. python design/07_fabricate.py [OUT_DIR [STUDY5_SUMMARY]]   (default design_out/07)
"""

import json
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import efn_jax as ej  # noqa: E402

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "design_out/07")


def build(name, layout, model, geom, n_chambers=None, inviscid=False):
    out = OUT / name
    iso = ej.Isolate(2, band=(0.0, 91.0), inviscid=True) if inviscid else ej.Isolate(2)
    pattern = ej.chamber_pattern(layout, geom, n_chambers=n_chambers)
    paths = pattern.write(out)
    loss = ej.fabrication_loss(iso, model, layout, pattern)
    back = ej.read_chamber_table(paths["csv"])
    built = eqx.tree_at(lambda m: m.layout, model, back.layout())
    loss["round_trip_leakage_difference"] = abs(
        iso.report(built)["leakage"] - loss["buildable"]["leakage"]
    )
    step = ej.response(built, ej.Step(1.0), jnp.asarray([0.0, 300.0]), method="lti")
    loss["static_tip_time_domain"] = float(step.tip[-1])
    loss["time_domain_bump"] = ej.verify_leakage(built, 2, inviscid=inviscid, horizon=30.0)
    (out / "summary.json").write_text(json.dumps(loss, indent=2, default=float))
    print(name, json.dumps({k: v for k, v in loss.items() if k != "pattern"}, default=float))
    return loss


def main(skip_psi2=False):
    OUT.mkdir(parents=True, exist_ok=True)
    act = ej.Actuator.gamus2018()
    geom = ej.ChamberGeometry.from_actuator(act)
    phi_bar = float(act.phi_bar)
    water = ej.Model.from_actuator(act, "water", tau_source="paper", n_modes=6, n_pressure_modes=40)
    inviscid = eqx.tree_at(lambda m: m.tau, water, jnp.asarray(1e-9))
    if not skip_psi2:
        build("psi2_inviscid", ej.ModeIsolating(2), inviscid.with_truncation(n_modes=10), geom, 25,
              inviscid=True)  # fmt: skip
    param = ej.BoundedChebyshev(10, phi_max=geom.phi_max, level=phi_bar)
    if len(sys.argv) > 2:  # study 5's summary.json: reuse its 30 % design at τ = 1e-2
        saved = json.loads(Path(sys.argv[2]).read_text())["tau=0.01"]["report"]["0.3"]
        layout = param.constrain(jnp.asarray(saved["coefficients"]))
    else:
        points = ej.trace_front(
            ej.Isolate(2), water, param, (1.0, 0.6, 0.3), reference=phi_bar, rounds=3, steps=40
        )
        layout = points[-1].layout
    # The design sits at Φ_max over most of the beam: its own budget (~50 chambers) exceeds
    # what fits with the end walls, so it is built with as many as fit.
    own = round(geom.chambers_per_unit_phi * float(layout.arc_length(1.0)))
    build("stroke30_tau0.01", layout, water, geom, n_chambers=min(own, geom.max_chambers))


if __name__ == "__main__":
    main(skip_psi2=(OUT / "psi2_inviscid" / "summary.json").exists())

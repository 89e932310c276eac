"""Study 5: leakage vs stroke fronts for isolating mode 2 at τ ∈ {1e-2, 0.1, 1}.

Table I actuator geometry (Φ̄ = 0.938, Φ_max = 1.877 from 2 mm chambers and 2 mm walls),
ζ = 0.11, N = 6 beam modes, M = 40 pressure modes; the leakage is the bump-weighted one
(Bump(1, 0.1), what `efn_jax.verify_leakage` recomputes in time); τ held along the front.
Continuation from the uniform layout down the floors; each point warm-started from the last.

    PYTHONPATH=. python design/05_stroke_front.py [OUT_DIR]      (default design_out/05)
"""

import json
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import efn_jax as ej  # noqa: E402
from efn_jax._stroke import plot_front  # noqa: E402

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "design_out/05")
TAUS = (1e-2, 0.1, 1.0)
FLOORS = (1.0, 0.8, 0.6, 0.45, 0.3, 0.2, 0.1)
REPORT_AT = (0.1, 0.3, 1.0)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    act = ej.Actuator.gamus2018()
    geom = ej.ChamberGeometry.from_actuator(act)
    phi_bar = float(act.phi_bar)
    base0 = ej.Model.from_actuator(act, "water", tau_source="paper", n_modes=6, n_pressure_modes=40)
    param = ej.BoundedChebyshev(10, phi_max=geom.phi_max, level=phi_bar)
    fronts, references, summary = {}, {}, {"phi_max": geom.phi_max, "phi_bar": phi_bar}
    for tau in TAUS:
        t0 = time.perf_counter()
        base = eqx.tree_at(lambda m: m.tau, base0, jnp.asarray(tau))
        iso = ej.Isolate(2)
        print(f"tau = {tau:g}", flush=True)
        points = ej.trace_front(
            iso, base, param, FLOORS, reference=phi_bar, rounds=3, steps=40, progress=True
        )
        label = f"tau={tau:g}"
        fronts[label] = points
        ref = ej.mode_isolating_reference(iso, base, 2, geom.phi_max, reference=phi_bar)
        references[label] = (ref["max_stroke"], ref["leakage"])
        rows = {}
        for floor in REPORT_AT:
            p = next(q for q in points if q.floor == floor)
            model = eqx.tree_at(lambda m: m.layout, base, p.layout)
            check = ej.verify_leakage(model, 2, horizon=30.0)
            step = ej.response(model, ej.Step(1.0), jnp.asarray([0.0, 300.0]), method="lti")
            stroke_time = float(step.tip[-1]) / (-float(base.gain) * phi_bar * 0.5)
            rows[f"{floor:g}"] = {
                "floor": floor,
                "stroke": p.stroke,
                "stroke_time_domain": stroke_time,
                "leakage": p.leakage,
                "leakage_time_domain": check["time"],
                "relative_difference": abs(check["time"] - p.leakage) / p.leakage,
                "psi2_at_equal_stroke": ref["leakage"] if p.stroke <= ref["max_stroke"] else None,
                "coefficients": np.asarray(p.params).tolist(),
            }
        summary[label] = {
            "points": [
                {"floor": q.floor, "stroke": q.stroke, "leakage": q.leakage, "steps": q.steps}
                for q in points
            ],
            "report": rows,
            "psi2": ref,
            "uniform_leakage": float(
                iso.leakage(eqx.tree_at(lambda m: m.layout, base, ej.Uniform(phi_bar)))
            ),
            "wall_s": time.perf_counter() - t0,
        }
        (OUT / "summary.json").write_text(json.dumps(summary, indent=2))
    ej.write_front(OUT / "front.csv", fronts)
    plot_front(OUT / "front.png", fronts, references)
    print(json.dumps(summary, indent=1, default=str))


if __name__ == "__main__":
    main()

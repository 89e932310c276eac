"""Study 6: two independent networks, mode 1 from inlet 1 and mode 2 from inlet 2.

Inviscid (τ → 0), ζ = 0.11, N = 10, band [0, 91] (ω₁..ω₃). Each network's layout is a
Chebyshev polynomial of degree 9 (∫Φ² = 1) optimised from the uniform layout with L-BFGS to
isolate its mode; the cross-leakage of inlet i is Σ_{n≠k_i} E_n/E_{k_i}. The final pair is
re-evaluated in time: each inlet's lti bump response projected on the modes
(`efn_jax.verify_leakage`), and the superposed response of both inlets at once against the
sum of the two closed-form single-network responses. Then the mode-1 network's stroke-aware
front at τ = 1e-2 (bounded Chebyshev, Table I Φ_max, bump-weighted leakage; mode 2's is
study 5's).

    PYTHONPATH=. python design/06_two_networks.py [OUT_DIR]      (default design_out/06)
"""

import json
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import efn_jax as ej  # noqa: E402

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "design_out/06")


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    base = ej.Model(tau=1e-6, zeta=0.11, n_modes=10, n_pressure_modes=20)
    layouts, summary = [], {}
    for mode in (1, 2):
        iso = ej.Isolate(mode, band=(0.0, 91.0), inviscid=True)
        r = ej.optimise(iso, base, ej.SmoothChebyshev(9), steps=300, target=-9.0, progress=False)
        layouts.append(r.layout)
        summary[f"network{mode}"] = {
            "mode": mode,
            "leakage": float(10 ** r.history[-1]),
            "steps": r.steps,
            "status": r.status,
            "coefficients": np.asarray(r.layout.coefficients).tolist(),
        }
        print(f"network {mode}: leakage {10 ** r.history[-1]:.3e} ({r.steps} steps)", flush=True)
    nets = ej.Networks.from_layouts(base, layouts)
    measures = [ej.Isolate(k, band=(0.0, 91.0), inviscid=True) for k in (1, 2)]
    E = ej.network_energies(nets, measures)
    cross = [float((E[i].sum() - E[i, i]) / E[i, i]) for i in range(2)]
    summary["cross_leakage_band"] = cross
    checks = [ej.verify_leakage(m, k, inviscid=True) for m, k in zip(nets.models, (1, 2))]
    summary["time_domain_bump"] = checks
    # Superposition in time: both inlets at once vs the sum of the single-network responses.
    T = jnp.linspace(0.0, 10.0, 201)
    both = ej.network_response(nets, [ej.Step(1.0), ej.Sine(0.5, 22.0)], T, method="lti")
    single = [
        ej.response(nets.models[0], ej.Step(1.0), T, method="closed"),
        ej.response(nets.models[1], ej.Sine(0.5, 22.0), T, method="closed"),
    ]
    summed = np.asarray(single[0].tip + single[1].tip)
    summary["superposition_lti_vs_closed_max_abs"] = float(np.max(np.abs(both.tip - summed)))
    summary["superposition_scale"] = float(np.max(np.abs(summed)))
    # Stroke-aware fronts of each network at τ = 1e-2 (water, paper).
    act = ej.Actuator.gamus2018()
    geom = ej.ChamberGeometry.from_actuator(act)
    phi_bar = float(act.phi_bar)
    water = ej.Model.from_actuator(act, "water", tau_source="paper", n_modes=6, n_pressure_modes=40)
    param = ej.BoundedChebyshev(10, phi_max=geom.phi_max, level=phi_bar)
    # Mode 2's front at τ = 1e-2 is study 5's; here the mode-1 network's (stroke up to 1.6).
    for mode, floors in ((1, (1.0, 1.3, 1.6)),):
        iso = ej.Isolate(mode)
        points = ej.trace_front(
            iso, water, param, floors, reference=phi_bar, rounds=3, steps=40, progress=True
        )
        last = eqx.tree_at(lambda m: m.layout, water, points[-1].layout)
        summary[f"front_tau0.01_mode{mode}"] = {
            "points": [
                {"floor": p.floor, "stroke": p.stroke, "leakage": p.leakage} for p in points
            ],
            "last_time_domain": ej.verify_leakage(last, mode, horizon=30.0),
        }
    (OUT / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(json.dumps(summary, indent=1, default=float))


if __name__ == "__main__":
    main()

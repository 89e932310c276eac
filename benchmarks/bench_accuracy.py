"""Error against a converged reference and wall time, per method, truncation and regime.

Scene: unit step inlet, uniform layout, ζ = 0.11, K = 1, tip deflection on a uniform time grid
(steady tip −1/2). Error = max over the grid of |D_tip − D_tip,ref| with the reference
``closed`` at N = 40, M = 4000 (smaller in ``tiny`` mode). Each row also reports its cost as a
ratio to ``closed`` at N = 10, M = 200 (the default truncation) timed in the same process.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from _common import bench, float32, max_error, model

import efn_jax as ej

REGIMES = (1e-4, 1e-2, 1.0, 100.0)

SIZES = {
    "full": {
        "regimes": REGIMES,
        "T_end": 10.0,
        "n_T": 201,
        "reference": (40, 4000),
        "baseline": (10, 200),
        "closed": [(3, 25), (5, 50), (10, 200), (20, 800), (40, 2000)],
        "lti": [(5, 50), (10, 200)],
        "ode": [
            ("dopri8", 1e-6, 1e-8),
            ("dopri8", 1e-9, 1e-11),
            ("tsit5", 1e-6, 1e-8),
            ("tsit5", 1e-8, 1e-10),
        ],
        "ode_modes": (10, 200),
        "pde": [16, 32, 64],
        "pde_modes": 10,
        "pde_tol": (1e-7, 1e-9),
        "fd": [16, 32, 64],
        "repeats": 5,
        "budget_s": 15.0,
    },
    "quick": {
        "regimes": REGIMES,
        "T_end": 4.0,
        "n_T": 101,
        "reference": (40, 4000),
        "baseline": (10, 200),
        "closed": [(3, 25), (5, 50), (10, 200), (20, 800)],
        "lti": [(10, 200)],
        "ode": [("dopri8", 1e-6, 1e-8), ("dopri8", 1e-9, 1e-11), ("tsit5", 1e-6, 1e-8)],
        "ode_modes": (5, 50),
        "pde": [16, 32],
        "pde_modes": 5,
        "pde_tol": (1e-6, 1e-8),
        "fd": [16, 32],
        "repeats": 3,
        "budget_s": 4.0,
    },
    "tiny": {
        "regimes": (1e-2,),
        "T_end": 1.0,
        "n_T": 21,
        "reference": (10, 200),
        "baseline": (3, 25),
        "closed": [(3, 25)],
        "lti": [(3, 25)],
        "ode": [("dopri8", 1e-6, 1e-8)],
        "ode_modes": (3, 25),
        "pde": [8],
        "pde_modes": 3,
        "pde_tol": (1e-6, 1e-8),
        "fd": [8],
        "repeats": 2,
        "budget_s": 1.0,
    },
}


def _configs(size):
    """(method, N, M, options, label) for every row (the reference excluded)."""
    rows = [("closed", n, m, {}, f"closed N={n} M={m}") for n, m in size["closed"]]
    rows += [("lti", n, m, {}, f"lti N={n} M={m}") for n, m in size["lti"]]
    n, m = size["ode_modes"]
    rows += [
        ("ode", n, m, {"solver": s, "rtol": r, "atol": a}, f"ode {s} rtol={r:g} N={n} M={m}")
        for s, r, a in size["ode"]
    ]
    rtol, atol = size["pde_tol"]
    for grid in size["pde"]:
        options = {"n_grid": grid, "rtol": rtol, "atol": atol}
        rows.append(
            ("pde", size["pde_modes"], 1, options, f"pde n_grid={grid} N={size['pde_modes']}")
        )
    rows += [("fd", 1, 1, {"n_grid": g}, f"fd n_grid={g}") for g in size["fd"]]
    return rows


def run(mode="quick", log=print):
    size = SIZES[mode]
    T = jnp.linspace(0.0, size["T_end"], size["n_T"])
    inlet = ej.Step(1.0)
    rows = []
    for tau in size["regimes"]:
        ref_model = model(tau, *size["reference"])
        ref_stats, ref = bench(
            lambda ref_model=ref_model: ej.response(ref_model, inlet, T).tip, repeats=2
        )
        reference = np.asarray(ref)
        base_model = model(tau, *size["baseline"])
        base_stats, _ = bench(
            lambda base_model=base_model: ej.response(base_model, inlet, T).tip,
            repeats=size["repeats"],
        )
        log(
            f"  τ={tau:g}: reference {ref_stats['time_s']:.3g} s, baseline {base_stats['time_s']:.3g} s"
        )
        configs = _configs(size)
        configs.append(("closed", *size["baseline"], {"dtype": "float32"}, "closed float32"))
        for method, n, m, options, label in configs:
            options = dict(options)
            dtype = options.pop("dtype", "float64")
            row = {
                "tau": tau,
                "method": method,
                "label": label,
                "N": n if method != "fd" else None,
                "M": m if method in ("closed", "lti", "ode") else None,
                "options": {k: v for k, v in options.items()},
                "dtype": dtype,
            }
            try:
                if dtype == "float32":
                    with float32():
                        m32 = model(np.float32(tau), n, m)
                        T32 = jnp.asarray(T, jnp.float32)
                        stats, tip = bench(
                            lambda m32=m32, T32=T32: ej.response(m32, inlet, T32).tip,
                            repeats=size["repeats"],
                            budget_s=size["budget_s"],
                        )
                else:
                    mdl = model(tau, n, m)
                    stats, tip = bench(
                        lambda mdl=mdl, method=method, options=options: (
                            ej.response(mdl, inlet, T, method=method, **options).tip
                        ),
                        repeats=size["repeats"],
                        budget_s=size["budget_s"],
                    )
                row.update(stats)
                row["error"] = max_error(tip, reference)
                row["ratio_to_closed"] = stats["time_s"] / base_stats["time_s"]
            except Exception as error:  # a method that cannot run this scene is recorded
                row["skipped"] = f"{type(error).__name__}: {error}"[:200]
            rows.append(row)
            log(
                f"    {label:40s} "
                + (
                    f"err {row['error']:.2e} time {row['time_s']:.3g} s "
                    f"(×{row['ratio_to_closed']:.3g} closed) compile {row['compile_s']:.2g} s"
                    if "error" in row
                    else f"skipped: {row['skipped']}"
                )
            )
    return {
        "scene": {
            "inlet": "Step(1.0)",
            "layout": "Uniform(1.0)",
            "zeta": 0.11,
            "T_end": size["T_end"],
            "n_T": size["n_T"],
            "output": "tip",
            "reference": "closed N={} M={}".format(*size["reference"]),
            "baseline": "closed N={} M={}".format(*size["baseline"]),
        },
        "rows": rows,
        "ode_regime_ratio": _ode_regime_ratio(rows),
    }


def _ode_regime_ratio(rows):
    """Cost of each ode configuration at τ = 1e-4 over its cost at τ = 1 (target ≤ 10)."""
    out = {}
    for row in rows:
        if row["method"] != "ode" or "time_s" not in row:
            continue
        out.setdefault(row["label"], {})[row["tau"]] = row["time_s"]
    return {
        label: times[1e-4] / times[1.0]
        for label, times in out.items()
        if 1e-4 in times and 1.0 in times
    }

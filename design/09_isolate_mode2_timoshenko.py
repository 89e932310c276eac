"""Study 5: isolate mode 2 on the thick (Timoshenko) Table I beam, inviscid.

On a Timoshenko beam an eigen-curvature Φ drives mode n through g_n = ω_n⁻² ∫ Φ Θ_n' dX
(docs/timoshenko.md §3). The Θ_n' are not orthogonal (only the mass and stiffness forms are),
so neither Φ = Ψ₂'' (the EB answer) nor Φ = Θ₂' isolates mode 2. Within a Chebyshev family of
degree N − 1 the isolating layout is the null vector of the (N − 1) × N matrix
A_nj = ω_n⁻² ∫ T_j(2X − 1) Θ_n' dX, n ≠ 2: g_n vanishes exactly for every n ≤ N, n ≠ 2.

Run:  PYTHONPATH=$PWD python design/09_isolate_mode2_timoshenko.py [--out DIR]

It prints, for Φ = Ψ₂'', Φ = Θ₂' and the designed layout, two leakages on the Timoshenko
model: the forcing ratio max_{n≠2} |g_n|/|g_2| and the band-energy leakage of the design
module (``efn_jax.leakage``, band [0, 91], ζ = 0.11, inviscid), each with N = 10 (the model
the layout is designed for) and N = 20 (the modes above it: the honest tail), and the forcing
ratio with N = 40; ``chebyshev19`` is the same construction for N = 20.
"""

from __future__ import annotations

import argparse
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

import efn_jax as ej  # noqa: E402

R2, S2 = ej.Actuator.gamus2018().beam_parameters().values()
BAND = (0.0, 91.0)


def gauss(n_panels=200, order=20):
    t, w = np.polynomial.legendre.leggauss(order)
    e = np.linspace(0, 1, n_panels + 1)
    h = 0.5 * np.diff(e)
    return (e[:-1, None] + h[:, None] * (t + 1)).ravel(), (h[:, None] * w).ravel()


def forcing(phi_values, n_modes, x, w):
    basis = ej.TimoshenkoBasis(n_modes, R2, S2)
    curvature = np.asarray(basis.curvature(jnp.asarray(x)))
    return (w * phi_values) @ curvature / np.asarray(basis.frequencies()) ** 2


def design_chebyshev(n_modes, mode=2):
    """Chebyshev coefficients (degree n_modes − 1, ∫Φ² = 1) with g_n = 0 for n ≤ N, n ≠ mode."""
    x, w = gauss()
    V = np.polynomial.chebyshev.chebvander(2 * x - 1, n_modes - 1)
    basis = ej.TimoshenkoBasis(n_modes, R2, S2)
    A = (np.asarray(basis.curvature(jnp.asarray(x))) / np.asarray(basis.frequencies()) ** 2).T
    A = A @ (w[:, None] * V)
    _, _, vh = np.linalg.svd(np.delete(A, mode - 1, axis=0))
    c = vh[-1]
    c = c / np.sqrt(w @ (V @ c) ** 2)
    if (w @ ((1 - x) * (V @ c))) < 0:  # positive static stroke moment, like Φ ≡ 1
        c = -c
    return c


def model_for(layout, n_modes):
    return ej.Model(
        tau=1e-6,
        zeta=0.11,
        layout=layout,
        beam="timoshenko",
        rotary_inertia=R2,
        shear_flexibility=S2,
        n_modes=n_modes,
        n_pressure_modes=20,
    )


def main(out=None):
    x, w = gauss()
    basis = ej.TimoshenkoBasis(2, R2, S2)
    theta2 = np.asarray(basis.curvature(jnp.asarray(x)))[:, 1]
    scale = 1.0 / np.sqrt(w @ theta2**2)
    coefficients = design_chebyshev(10)
    coefficients19 = design_chebyshev(20)
    layouts = {
        "psi2''": (ej.ModeIsolating(2), np.asarray(ej.mode_shape(jnp.asarray(x), 2, 2))[:, -1]),
        "theta2'": (None, theta2 * scale),
        "chebyshev9": (
            ej.Chebyshev(jnp.asarray(coefficients)),
            np.polynomial.chebyshev.chebval(2 * x - 1, coefficients),
        ),
        "chebyshev19": (
            ej.Chebyshev(jnp.asarray(coefficients19)),
            np.polynomial.chebyshev.chebval(2 * x - 1, coefficients19),
        ),
    }
    results = {}
    for name, (layout, values) in layouts.items():
        row = {}
        for N in (10, 20, 40):
            g = forcing(values, N, x, w)
            row[f"forcing_ratio_N{N}"] = float(np.abs(np.delete(g, 1)).max() / abs(g[1]))
            if layout is not None and N <= 20:
                row[f"band_leakage_N{N}"] = ej.leakage(
                    model_for(layout, N), 2, band=BAND, inviscid=True
                )
        results[name] = row
        print(name, json.dumps(row))
    stroke = float(w @ ((1 - x) * np.polynomial.chebyshev.chebval(2 * x - 1, coefficients)))
    uniform = float(w @ (1 - x))  # ∫(1 − X)·1 with ∫1² = 1
    results["chebyshev9"]["stroke_fraction"] = stroke / uniform
    results["chebyshev9"]["coefficients"] = coefficients.tolist()
    results["chebyshev9"]["corr_with_psi2''"] = float(
        np.corrcoef(layouts["chebyshev9"][1], layouts["psi2''"][1])[0, 1]
    )
    print("stroke fraction", stroke / uniform)
    if out is not None:
        out = pathlib.Path(out)
        out.mkdir(parents=True, exist_ok=True)
        X = np.linspace(0, 1, 201)
        np.savetxt(
            out / "layout.csv",
            np.stack([X, np.polynomial.chebyshev.chebval(2 * X - 1, coefficients)], 1),
            delimiter=",",
            header="X,Phi",
            comments="",
        )
        (out / "summary.json").write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None)
    main(parser.parse_args().out)

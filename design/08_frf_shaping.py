"""Study 8: FRF shaping — a peak at ω₂ with the other resonances 20 dB down, and a target curve.

Water (τ = 1e-2, paper), ζ = 0.11, N = 6, M = 40, Table I Φ_max (bounded Chebyshev, degree 10).
(a) PeakAt(ν* = α₂², bound 0.1): maximise |H(ν*)| with |H(ω_n)| ≤ 0.1 |H(ν*)| for n ≠ 2.
(b) MatchMagnitude: the tip FRF of the uniform layout with its first resonance lowered by 12 dB
    (a Gaussian notch in dB around ω₁), over ν ∈ [0.5, 80].
Both re-evaluated in time: lti sine responses at ν* (a) and at the band's frequencies (b),
amplitudes by least squares over the last two periods.

    PYTHONPATH=. python design/08_frf_shaping.py [OUT_DIR]      (default design_out/08)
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

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "design_out/08")


def sine_amplitude(model, nu, settle=80.0):
    period = 2 * np.pi / nu
    T = np.linspace(0.0, settle + 2 * period, 4001)
    r = ej.response(model, ej.Sine(1.0, nu), jnp.asarray(T), method="lti", max_step=period / 200)
    keep = T >= settle
    basis = np.stack([np.cos(nu * T[keep]), np.sin(nu * T[keep])], axis=1)
    coef, *_ = np.linalg.lstsq(basis, np.asarray(r.tip)[keep], rcond=None)
    return float(np.hypot(*coef))


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    act = ej.Actuator.gamus2018()
    geom = ej.ChamberGeometry.from_actuator(act)
    phi_bar = float(act.phi_bar)
    water = ej.Model.from_actuator(act, "water", tau_source="paper", n_modes=6, n_pressure_modes=40)
    param = ej.BoundedChebyshev(10, phi_max=geom.phi_max, level=phi_bar)
    omega = np.asarray(ej.cantilever_eigenvalues(6)) ** 2
    summary = {}
    peak = ej.PeakAt(float(omega[1]), bound=0.1)
    uniform = eqx.tree_at(lambda m: m.layout, water, ej.Uniform(phi_bar))
    r = ej.optimise(peak, water, param, steps=80, progress=False)
    rep = peak.report(r.model)
    rep["uniform"] = peak.report(uniform)
    rep["amplitude_time_domain"] = sine_amplitude(r.model, float(omega[1]))
    rep["steps"], rep["status"] = r.steps, r.status
    summary["peak_at_omega2"] = rep
    print("peak", json.dumps(rep, default=float), flush=True)
    nu = np.linspace(0.5, 80.0, 40)
    H0 = np.abs(np.asarray(ej.frf(uniform, nu).tip))
    target = 20 * np.log10(H0) - 12.0 * np.exp(-0.5 * ((nu - omega[0]) / 1.0) ** 2)
    match = ej.MatchMagnitude(nu, target)
    r2 = ej.optimise(match, water, param, steps=80, progress=False)
    rep2 = match.report(r2.model)
    rep2["uniform"] = match.report(uniform)
    probe = [1, 3, 12, 25]
    rep2["time_domain_check"] = [
        {
            "nu": float(nu[i]),
            "frf_db": float(20 * np.log10(abs(complex(ej.frf(r2.model, nu[i]).tip[0])))),
            "time_db": 20 * np.log10(sine_amplitude(r2.model, float(nu[i]))),
        }
        for i in probe
    ]
    rep2["steps"], rep2["status"] = r2.steps, r2.status
    summary["match_notch"] = rep2
    print("match", json.dumps(rep2, default=float), flush=True)
    (OUT / "summary.json").write_text(json.dumps(summary, indent=2, default=float))


if __name__ == "__main__":
    main()

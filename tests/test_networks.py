"""Several channel networks in one beam (efn_jax._design._networks).

References: (i) one network is today's single model, bit for bit; (ii) two networks with
proportional layouts ``Φ`` and ``cΦ`` (c > 0) share the channel coordinate ``X_f`` (it is
normalised), so with one τ and one inlet they must equal a single model with layout
``(1 + c)Φ`` — a different computation of the coupling (``g``, ``j`` are linear in Φ); with
``c = −1`` (the same channel on the far side) the deflection must vanish; (iii) a network's
pressure depends on nothing but its own inlet, τ and ``X_f``; (iv) the inviscid modal
excitations of ``Ψ_1''`` and ``Ψ_2''`` are orthogonal (``∫Ψ_m''Ψ_n'' = α_n⁴δ_mn``), so each inlet
drives its own mode only, which a time response (lti) confirms.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej

BASE = ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8)
T = jnp.linspace(0.0, 6.0, 7)
NU = np.array([0.5, 3.5, 22.0, 40.0])
X = np.array([0.5, 1.0])


@pytest.mark.slow
def test_one_network_is_todays_model():
    layout = ej.Chebyshev([0.4, -1.0, 0.3])
    model = ej.Model(tau=0.1, zeta=0.11, gain=1.3, layout=layout, n_modes=4, n_pressure_modes=8)
    nets = ej.Networks([model])
    r1 = ej.network_response(nets, [ej.Step(1.0)], T, X)
    r0 = ej.response(model, ej.Step(1.0), T, X)
    np.testing.assert_allclose(r1.deflection, r0.deflection, rtol=0, atol=1e-14)
    np.testing.assert_allclose(r1.pressure[..., 0], r0.pressure, rtol=0, atol=1e-14)
    f1, f0 = ej.network_frf(nets, NU, X), ej.frf(model, NU, X)
    np.testing.assert_allclose(f1.deflection[..., 0], f0.deflection, rtol=0, atol=1e-14)
    q1, q0 = ej.network_modal_excitation(nets, NU), ej.modal_excitation(model, NU)
    np.testing.assert_allclose(q1[..., 0], q0, rtol=0, atol=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("c", [2.0, -1.0])
def test_superposition_against_one_combined_network(c):
    phi = ej.Chebyshev([1.0, 0.5, -0.2])
    scaled = ej.Chebyshev(c * phi.coefficients)
    nets = ej.Networks.from_layouts(BASE, [phi, scaled])
    inlet = ej.Step(1.0)
    r = ej.network_response(nets, [inlet, inlet], T, X)
    fr = ej.network_frf(nets, NU, X)
    if c < 0:
        # The same channel mirrored: the two bending moments cancel everywhere.
        scale = float(np.max(np.abs(r.per_network)))
        assert np.max(np.abs(r.deflection)) <= 1e-13 * scale
        assert np.max(np.abs(fr.deflection.sum(-1))) <= 1e-13 * float(np.max(np.abs(fr.tip)))
        return
    combined = ej.Model(
        tau=BASE.tau, zeta=BASE.zeta, layout=ej.Chebyshev((1 + c) * phi.coefficients), n_modes=4,
        n_pressure_modes=8,
    )  # fmt: skip
    ref = ej.response(combined, inlet, T, X)
    np.testing.assert_allclose(r.deflection, ref.deflection, rtol=1e-12, atol=1e-14)
    # One channel coordinate and one inlet: the two networks carry the same pressure.
    np.testing.assert_allclose(r.pressure[..., 0], r.pressure[..., 1], rtol=1e-13)
    ref_f = ej.frf(combined, NU, X).deflection
    np.testing.assert_allclose(fr.deflection.sum(-1), ref_f, rtol=1e-12)


@pytest.mark.slow
def test_each_network_pressure_is_its_own():
    a = ej.Chebyshev([1.0, 0.5])
    nets1 = ej.Networks.from_layouts(BASE, [a, ej.Uniform(1.0)], taus=[0.05, 0.01])
    nets2 = ej.Networks.from_layouts(BASE, [a, ej.ModeIsolating(2)], taus=[0.05, 1.0])
    r1 = ej.network_response(nets1, [ej.Step(1.0), ej.Step(2.0)], T, X)
    r2 = ej.network_response(nets2, [ej.Step(1.0), ej.Sine(0.7, 3.0)], T, X)
    np.testing.assert_array_equal(r1.pressure[..., 0], r2.pressure[..., 0])
    assert not np.allclose(r1.pressure[..., 1], r2.pressure[..., 1])
    # The FRF matrix column of an inlet does not see the other network either.
    f1, f2 = ej.network_frf(nets1, NU, X), ej.network_frf(nets2, NU, X)
    np.testing.assert_array_equal(f1.deflection[..., 0], f2.deflection[..., 0])


@pytest.mark.slow
def test_two_networks_drive_one_mode_each():
    # Ψ_1'' from inlet 1, Ψ_2'' from inlet 2: inviscid cross-leakage at quadrature level.
    nets = ej.Networks.from_layouts(
        BASE, [ej.ModeIsolating(1), ej.ModeIsolating(2)], taus=[1e-9, 1e-9]
    )
    q = np.abs(np.asarray(ej.network_modal_excitation(nets, 0.0))[0])  # (N, I)
    assert q[1, 0] <= 1e-13 * q[0, 0] and q[0, 1] <= 1e-13 * q[1, 1]
    E = ej.network_energies(nets, [ej.Isolate(1, inviscid=True), ej.Isolate(2, inviscid=True)])
    assert (E[0].sum() - E[0, 0]) / E[0, 0] < 1e-20
    assert (E[1].sum() - E[1, 1]) / E[1, 1] < 1e-20
    # Independent: an lti bump response of inlet 2, projected on Ψ_1 and Ψ_2 by 48-node
    # Gauss–Legendre in X (exact to rounding for these smooth shapes).
    t, w = np.polynomial.legendre.leggauss(48)
    x, w = 0.5 * (t + 1.0), 0.5 * w
    r = ej.response(
        nets.models[1], ej.Bump(1.0, 0.1), jnp.linspace(0.0, 4.0, 81), x, method="lti",
        max_step=0.1 / 64,
    )  # fmt: skip
    psi = np.asarray(ej.mode_shape(jnp.asarray(x), 2))  # (P, 2)
    a = np.asarray(r.deflection) @ (w[:, None] * psi)
    assert np.max(np.abs(a[:, 0])) <= 1e-6 * np.max(np.abs(a[:, 1]))


def test_networks_must_share_the_beam():
    other = ej.Model(tau=1e-2, zeta=0.2, n_modes=4, n_pressure_modes=8)
    with pytest.raises(ValueError, match=r"models\[1\]\.zeta = 0\.2 differs"):
        ej.Networks([BASE, other])
    with pytest.raises(ValueError, match=r"n_modes = 5 differs"):
        ej.Networks([BASE, BASE.with_truncation(n_modes=5)])
    with pytest.raises(ValueError, match=r"one inlet per network \(2\), got 1"):
        ej.network_response(ej.Networks([BASE, BASE]), [ej.Step(1.0)], T)
    with pytest.raises(ValueError, match="at least one network"):
        ej.Networks([])
    # one beam, one theory: Timoshenko next to Euler–Bernoulli, or other r², s², is refused
    thick = dict(beam="timoshenko", rotary_inertia=3e-4, shear_flexibility=1.05e-3)
    timo = ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8, **thick)
    with pytest.raises(ValueError, match=r"models\[1\] is on the beam \(beam='timoshenko'"):
        ej.Networks([BASE, timo])
    thicker = ej.Model(
        tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8, **thick | {"rotary_inertia": 6e-4}
    )
    with pytest.raises(ValueError, match=r"rotary_inertia=0\.0006.*one theory, one r², one s²"):
        ej.Networks([timo, thicker])
    assert len(ej.Networks([timo, timo]).models) == 2  # the same thick beam twice is fine

"""Unit tests of the fit's warnings (:func:`efn_jax._fit._fit.diagnose`, :func:`data_warnings`).

Reference: the contract of ``diagnose`` (a parameter on a bound of :data:`BOUNDS`, a residual
more than 10× the noise of the data and above 0.1 % of the signal, all-zero data, deflections
larger than the beam for '# units: si'), on hand-made results and data; no fit is computed
except in the slow test, which fits noiseless synthetic data and must give no warning.
"""

from __future__ import annotations

import types

import numpy as np
import pytest


def _series(D, units="nondimensional"):
    from efn_jax._fit._data import TimeSeries

    return TimeSeries(np.linspace(0.0, 20.0, D.size), D, units=units)


def _signal(n=201, noise=1e-3, seed=0):
    T = np.linspace(0.0, 20.0, n)
    rng = np.random.default_rng(seed)
    return 1.0 - np.exp(-0.2 * T) * np.cos(T) + noise * rng.standard_normal(n)


def _result(data, estimates=None, sigma=1e-3, converged=True):
    estimates = estimates or {"zeta": 0.2, "gain": 1.0, "tau": 0.5}
    return types.SimpleNamespace(
        converged=converged,
        steps=12,
        estimates=estimates,
        stderr={k: 0.01 for k in estimates},
        data=data,
        sigma=sigma,
    )


def test_all_zero_data_warn():
    from efn_jax._fit._fit import data_warnings

    warnings = data_warnings(_series(np.zeros(51)))
    assert warnings == ["the measured deflection is zero everywhere: there is nothing to fit"]


def test_a_result_on_a_bound_warns_with_name_value_and_range():
    from efn_jax._fit._fit import diagnose

    data = _series(_signal())
    warnings = diagnose(_result(data, {"zeta": 0.999, "gain": 1.0, "tau": 0.5}))
    assert len(warnings) == 1
    assert warnings[0].startswith(
        "zeta = 0.999 ± 0.01 sits on the bound of its range (0.0001, 0.999)"
    )


def test_a_residual_far_above_the_noise_warns():
    from efn_jax._fit._fit import diagnose

    data = _series(_signal(noise=1e-4))
    (warning,) = diagnose(_result(data, sigma=0.05))
    assert (
        "the residual σ = 0.05 is" in warning and "the model does not describe the data" in warning
    )


def test_millimetres_labelled_si_warn_without_strict():
    """A deflection 10× the beam length in an SI file is a warning (``--strict`` makes it an error)."""
    import efn_jax as ej
    from efn_jax._fit._fit import data_warnings

    act = ej.Actuator.gamus2018()
    D = _signal(noise=0.0) * 10.0 * float(act.L) / float(act.h)  # d = 10 L at the peak
    (warning,) = data_warnings(_series(D, units="si"), act)
    assert "the beam length L = 0.2 m: implausible for '# units: si'" in warning
    assert "millimetres labelled as metres?" in warning


def test_a_sound_fit_has_no_warning():
    from efn_jax._fit._fit import diagnose

    data = _series(_signal(noise=1e-3))
    assert diagnose(_result(data, sigma=1.1e-3)) == []


def test_an_unconverged_fit_says_so():
    from efn_jax._fit._fit import diagnose

    data = _series(_signal())
    assert diagnose(_result(data, converged=False)) == [
        "the solver stopped after 12 steps without converging"
    ]


@pytest.mark.slow
def test_a_real_clean_fit_has_no_warning():
    """Noiseless synthetic step data of the fitted model itself: a fit with no warning."""
    import efn_jax as ej
    from efn_jax._fit._fit import diagnose

    truth = ej.Model(tau=0.5, zeta=0.2, n_modes=4, n_pressure_modes=8)
    T = np.linspace(0.0, 20.0, 81)
    rng = np.random.default_rng(1)
    D = np.asarray(ej.response(truth, ej.Step(1.0), T).tip) + 1e-4 * rng.standard_normal(T.size)
    start = ej.Model(tau=0.3, zeta=0.3, n_modes=4, n_pressure_modes=8)
    result = ej.fit(_series(D), start, ej.Step(1.0))
    assert abs(result.estimates["zeta"] - 0.2) < 1e-2
    assert diagnose(result) == []

"""Bad arguments of the core layer: the error names the parameter, its value and the range.

The parameters, ``Actuator`` and fluids, every inlet and every layout, ``Model`` and the
traced checks under ``jax.jit`` (``Model.checked`` / ``Inlet.checked``).

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import numpy as np
import pytest
from _bad_inputs import (
    INF,
    NAN,
    _api_actuator,
    _jit,
    api_params,
    check_raises_naming_it,
)

# -- the Python API --------------------------------------------------------------------------


def test_api_values_name_the_parameter():
    import efn_jax as ej

    with pytest.raises(TypeError, match="Step.amplitude must be a real number, got 'a'"):
        ej.Step("a")
    with pytest.raises(TypeError, match="Bump.width must be a real number"):
        ej.Bump(1.0, None)


def test_inlet_and_layout_are_abstract_and_their_subclasses_final():
    import efn_jax as ej

    with pytest.raises(TypeError, match="abstract"):
        ej.Inlet()
    with pytest.raises(TypeError, match="abstract"):
        ej.Layout()
    with pytest.raises(TypeError, match="Step is final"):

        class _MyStep(ej.Step):
            pass

    with pytest.raises(TypeError, match="Uniform is final"):

        class _MyUniform(ej.Uniform):
            pass


API_CASES = [
    # ej.Model
    (
        "model-tau-string",
        lambda ej: ej.Model(tau="abc", zeta=0.1),
        TypeError,
        "Model.tau must be a real number, got 'abc'",
    ),
    (
        "model-tau-negative",
        lambda ej: ej.Model(tau=-1.0, zeta=0.1),
        ValueError,
        "Model.tau must be finite and in (0.0, inf), got -1.0",
    ),
    (
        "model-tau-nan",
        lambda ej: ej.Model(tau=NAN, zeta=0.1),
        ValueError,
        "Model.tau must be finite and in (0.0, inf), got nan",
    ),
    (
        "model-tau-inf",
        lambda ej: ej.Model(tau=INF, zeta=0.1),
        ValueError,
        "Model.tau must be finite and in (0.0, inf), got inf",
    ),
    (
        "model-tau-shape",
        lambda ej: ej.Model(tau=np.ones(3), zeta=0.1),
        ValueError,
        "Model.tau must have shape (), got shape (3,)",
    ),
    (
        "model-zeta-1.5",
        lambda ej: ej.Model(tau=0.1, zeta=1.5),
        ValueError,
        "Model.zeta must be finite and in [0.0, 1.0), got 1.5",
    ),
    (
        "model-zeta-negative",
        lambda ej: ej.Model(tau=0.1, zeta=-0.1),
        ValueError,
        "Model.zeta must be finite and in [0.0, 1.0), got -0.1",
    ),
    (
        "model-gain-nan",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, gain=NAN),
        ValueError,
        "Model.gain must be finite",
    ),
    (
        "model-gain-string",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, gain="x"),
        TypeError,
        "Model.gain must be a real number, got 'x'",
    ),
    (
        "model-n-modes-zero",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_modes=0),
        ValueError,
        "Model.n_modes must be in [1, 5000], got 0",
    ),
    (
        "model-n-modes-float",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_modes=2.5),
        TypeError,
        "Model.n_modes must be an integer, got 2.5",
    ),
    (
        "model-n-pressure-modes-negative",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_pressure_modes=-3),
        ValueError,
        "Model.n_pressure_modes must be in [1, 100000], got -3",
    ),
    (
        "model-order-zero",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, order=0),
        ValueError,
        "Model.order must be in [1, 64], got 0",
    ),
    (
        "model-n-panels-zero",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_panels=0),
        ValueError,
        "Model.n_panels must be in [1, 100000], got 0",
    ),
    (
        "model-beam-typo",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, beam="timoshenk"),
        ValueError,
        "Model.beam must be one of ('euler-bernoulli', 'timoshenko'), got 'timoshenk'",
    ),
    (
        "model-length-ratio-negative",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, length_ratio=-1.0),
        ValueError,
        "Model.length_ratio must be finite and in [0.0, inf), got -1.0",
    ),
    (
        "model-layout-not-a-layout",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, layout=1.0),
        TypeError,
        "Model.layout must be an efn_jax Layout, got 1.0",
    ),
    (
        "model-rotary-inertia-negative",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, rotary_inertia=-1.0),
        ValueError,
        "Model.rotary_inertia must be finite and in [0, 1], got -1.0",
    ),
    # ej.Actuator, ej.fluid
    (
        "actuator-E-negative",
        lambda ej: _api_actuator(E=-1.0),
        ValueError,
        "Actuator.E must be a finite positive Young's modulus in Pa, got -1.0",
    ),
    (
        "actuator-E-nan",
        lambda ej: _api_actuator(E=NAN),
        ValueError,
        "Actuator.E must be a finite positive Young's modulus in Pa, got nan",
    ),
    (
        "actuator-h-string",
        lambda ej: _api_actuator(h="x"),
        TypeError,
        "Actuator.h must be a real number, got 'x'",
    ),
    (
        "actuator-zeta-one",
        lambda ej: _api_actuator(zeta=1.0),
        ValueError,
        "Actuator.zeta must be a finite damping ratio in [0, 1), got 1.0",
    ),
    (
        "actuator-h_f-above-h",
        lambda ej: _api_actuator(h_f=1.0),
        ValueError,
        "Actuator.h_f must be smaller than Actuator.h = 0.012 m",
    ),
    (
        "actuator-l-below-L",
        lambda ej: _api_actuator(l=0.01),
        ValueError,
        "Actuator.l must exceed Actuator.L = 0.2 m",
    ),
    (
        "actuator-poisson-0.7",
        lambda ej: _api_actuator(poisson_ratio=0.7),
        ValueError,
        "Actuator.poisson_ratio must be finite and in (-1, 0.5], got 0.7",
    ),
    (
        "fluid-unknown",
        lambda ej: ej.fluid("watr"),
        ValueError,
        "unknown fluid 'watr' (did you mean 'water'?)",
    ),
    (
        "fluid-negative-viscosity",
        lambda ej: ej.fluid(-1.0),
        ValueError,
        "Fluid.viscosity must be a finite positive viscosity in Pa·s, got -1.0",
    ),
    # every inlet
    (
        "step-string",
        lambda ej: ej.Step("a"),
        TypeError,
        "Step.amplitude must be a real number, got 'a'",
    ),
    ("step-nan", lambda ej: ej.Step(NAN), ValueError, "Step.amplitude must be finite, got nan"),
    (
        "step-array",
        lambda ej: ej.Step(np.ones(2)),
        ValueError,
        "Step.amplitude must have shape (), got shape (2,)",
    ),
    (
        "smoothed-step-delta-zero",
        lambda ej: ej.SmoothedStep(1.0, 0.0),
        ValueError,
        "SmoothedStep.delta must be a rise time in units of 1/Omega (finite, > 0), got 0.0",
    ),
    (
        "smoothed-step-delta-negative",
        lambda ej: ej.SmoothedStep(1.0, -1.0),
        ValueError,
        "SmoothedStep.delta must be a rise time in units of 1/Omega (finite, > 0), got -1.0",
    ),
    (
        "release-inf",
        lambda ej: ej.Release(INF),
        ValueError,
        "Release.amplitude must be finite, got inf",
    ),
    (
        "sine-frequency-negative",
        lambda ej: ej.Sine(1.0, -1.0),
        ValueError,
        "Sine.frequency must be a finite angular frequency >= 0, got -1.0",
    ),
    (
        "sine-phase-nan",
        lambda ej: ej.Sine(1.0, 1.0, NAN),
        ValueError,
        "Sine.phase must be finite, got nan",
    ),
    (
        "bump-width-zero",
        lambda ej: ej.Bump(1.0, 0.0),
        ValueError,
        "Bump.width must be a duration in units of 1/Omega (finite, > 0), got 0.0",
    ),
    (
        "bump-width-none",
        lambda ej: ej.Bump(1.0, None),
        TypeError,
        "Bump.width must be a real number, got None",
    ),
    (
        "samples-decreasing",
        lambda ej: ej.Samples([0.0, 2.0, 1.0], [0.0, 1.0, 1.0]),
        ValueError,
        "Samples.times must be strictly increasing; entry 2 (1.0) does not exceed entry 1 (2.0)",
    ),
    (
        "samples-shape",
        lambda ej: ej.Samples([0.0, 1.0, 2.0], [0.0, 1.0]),
        ValueError,
        "Samples.values must have the shape of Samples.times (3,), got (2,)",
    ),
    (
        "samples-nan",
        lambda ej: ej.Samples([0.0, 1.0], [0.0, NAN]),
        ValueError,
        "Samples: sample 1 is not finite (T = 1.0, value nan)",
    ),
    (
        "samples-negative-start",
        lambda ej: ej.Samples([-1.0, 1.0], [0.0, 1.0]),
        ValueError,
        "Samples.times must start at T >= 0, got -1.0",
    ),
    # every layout
    (
        "uniform-nan",
        lambda ej: ej.Uniform(NAN),
        ValueError,
        "Uniform.value must be finite, got nan",
    ),
    (
        "uniform-string",
        lambda ej: ej.Uniform("x"),
        TypeError,
        "layout values must be real numbers, got 'x'",
    ),
    ("uniform-zero", lambda ej: ej.Uniform(0.0), ValueError, "Uniform.value must be non-zero"),
    (
        "segments-edges",
        lambda ej: ej.Segments([1.0, 2.0], [0.0, 0.7, 0.5]),
        ValueError,
        "Segments.edges must increase strictly from 0 to 1, got [0.0, 0.7, 0.5]",
    ),
    (
        "segments-edges-length",
        lambda ej: ej.Segments([1.0, 2.0], [0.0, 1.0]),
        ValueError,
        "Segments.edges must have shape (3,), got (2,)",
    ),
    (
        "segments-empty",
        lambda ej: ej.Segments([]),
        ValueError,
        "Segments.values must be a non-empty 1-D array, got shape (0,)",
    ),
    (
        "mode-isolating-zero",
        lambda ej: ej.ModeIsolating(0),
        ValueError,
        "ModeIsolating.mode must be in [1, 2000], got 0",
    ),
    (
        "mode-isolating-float",
        lambda ej: ej.ModeIsolating(2.5),
        TypeError,
        "ModeIsolating.mode must be an integer, got 2.5",
    ),
    (
        "chebyshev-empty",
        lambda ej: ej.Chebyshev([]),
        ValueError,
        "Chebyshev.coefficients must be a non-empty 1-D array, got shape (0,)",
    ),
    (
        "chebyshev-nan",
        lambda ej: ej.Chebyshev([1.0, NAN]),
        ValueError,
        "Chebyshev.coefficients must be finite, got [1.0, nan]",
    ),
    (
        "sampled-X-decreasing",
        lambda ej: ej.Sampled([0.5, 0.2], [1.0, 2.0]),
        ValueError,
        "Sampled.X must be strictly increasing",
    ),
    (
        "sampled-X-above-1",
        lambda ej: ej.Sampled([0.0, 1.5], [1.0, 2.0]),
        ValueError,
        "Sampled.X must be finite and in [0.0, 1.0], got [0.0, 1.5]",
    ),
    (
        "sampled-shape",
        lambda ej: ej.Sampled([0.0, 0.5, 1.0], [1.0, 2.0]),
        ValueError,
        "Sampled.values must have shape (3,), got (2,)",
    ),
    # traced invalid values under jax.jit (equinox.error_if, what the solvers attach)
    (
        "jit-tau-negative",
        lambda ej: _jit(lambda t: ej.Model(tau=t, zeta=0.1).checked().tau, -1.0),
        Exception,
        "Model.tau must be finite and in (0.0, inf), got a value <= 0.0 (traced)",
    ),
    (
        "jit-zeta-1.5",
        lambda ej: _jit(lambda z: ej.Model(tau=0.1, zeta=z).checked().zeta, 1.5),
        Exception,
        "Model.zeta must be finite and in [0.0, 1.0), got a value >= 1.0 (traced)",
    ),
    (
        "jit-gain-nan",
        lambda ej: _jit(lambda g: ej.Model(tau=0.1, zeta=0.1, gain=g).checked().gain, NAN),
        Exception,
        "Model.gain must be finite and in [-inf, inf], got NaN (traced)",
    ),
    (
        "jit-bump-width-negative",
        lambda ej: _jit(lambda w: ej.Bump(1.0, w).checked().width, -1.0),
        Exception,
        "Bump.width must be finite and in (0.0, inf), got a value <= 0.0 (traced)",
    ),
    (
        "jit-smoothed-step-delta-zero",
        lambda ej: _jit(lambda d: ej.SmoothedStep(1.0, d).checked().delta, 0.0),
        Exception,
        "SmoothedStep.delta must be finite and in (0.0, inf), got a value <= 0.0 (traced)",
    ),
    (
        "jit-sine-frequency-negative",
        lambda ej: _jit(lambda f: ej.Sine(1.0, f).checked().frequency, -1.0),
        Exception,
        "Sine.frequency must be finite and in [0.0, inf), got a value < 0.0 (traced)",
    ),
]


@pytest.mark.parametrize(("call", "kind", "expected"), api_params(API_CASES))
def test_bad_api_argument_raises_naming_it(call, kind, expected):
    """Every bad API argument raises the stated type; its first line names it and its range."""
    check_raises_naming_it(call, kind, expected)

"""efn_jax: a differentiable JAX model of a soft beam actuator with an embedded fluidic network."""

import importlib
from typing import TYPE_CHECKING

from ._frf import FrequencyResponse as FrequencyResponse
from ._frf import frf as frf
from ._frf import modal_excitation as modal_excitation
from ._frf import pressure_frf as pressure_frf
from ._inlets import Bump as Bump
from ._inlets import Inlet as Inlet
from ._inlets import Release as Release
from ._inlets import Samples as Samples
from ._inlets import Sine as Sine
from ._inlets import SmoothedRelease as SmoothedRelease
from ._inlets import SmoothedStep as SmoothedStep
from ._inlets import Step as Step
from ._layouts import Chebyshev as Chebyshev
from ._layouts import Layout as Layout
from ._layouts import ModeIsolating as ModeIsolating
from ._layouts import Sampled as Sampled
from ._layouts import Segments as Segments
from ._layouts import Uniform as Uniform
from ._model import Coupling as Coupling
from ._model import Model as Model
from ._modes import EulerBernoulliBasis as EulerBernoulliBasis
from ._modes import cantilever_eigenvalues as cantilever_eigenvalues
from ._modes import mode_shape as mode_shape
from ._modes import pressure_mode as pressure_mode
from ._modes import pressure_wavenumbers as pressure_wavenumbers
from ._params import FLUID_PRESETS as FLUID_PRESETS
from ._params import PAPER_QUOTED_TAU as PAPER_QUOTED_TAU
from ._params import Actuator as Actuator
from ._params import Fluid as Fluid
from ._params import fluid as fluid
from ._params import rectangular_channel_conductance as rectangular_channel_conductance
from ._planner import Plan as Plan
from ._planner import plan as plan
from ._pressure import harmonic_pressure as harmonic_pressure
from ._pressure import harmonic_pressure_series as harmonic_pressure_series
from ._pressure import release_pressure as release_pressure
from ._pressure import sine_pressure as sine_pressure
from ._pressure import smoothed_step_pressure as smoothed_step_pressure
from ._pressure import step_pressure as step_pressure
from ._response import METHODS as METHODS
from ._response import Response as Response
from ._response import pressure as pressure
from ._response import response as response

if TYPE_CHECKING:
    from ._design import ChannelCounts as ChannelCounts
    from ._design import Eliminate as Eliminate
    from ._design import Isolate as Isolate
    from ._design import SmoothChebyshev as SmoothChebyshev
    from ._design import design as design
    from ._design import leakage as leakage
    from ._design import optimise as optimise
    from ._design import verify_leakage as verify_leakage
    from ._fit import DataError as DataError
    from ._fit import FitResult as FitResult
    from ._fit import FrequencyData as FrequencyData
    from ._fit import TimeSeries as TimeSeries
    from ._fit import fit as fit
    from ._fit import read_data as read_data
    from ._fit import write_data as write_data

__version__ = "0.1.0"

# Design (optax) and calibration are imported on first use, so that ``import efn_jax`` does not
# pay for optimisers it may never need.
_LAZY = {
    "ChannelCounts": "._design",
    "Eliminate": "._design",
    "Isolate": "._design",
    "SmoothChebyshev": "._design",
    "design": "._design",
    "leakage": "._design",
    "optimise": "._design",
    "verify_leakage": "._design",
    "DataError": "._fit",
    "FitResult": "._fit",
    "FrequencyData": "._fit",
    "TimeSeries": "._fit",
    "fit": "._fit",
    "read_data": "._fit",
    "write_data": "._fit",
}


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'efn_jax' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))

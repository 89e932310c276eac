"""efn_jax: a differentiable JAX model of a soft beam actuator with an embedded fluidic network."""

from ._frf import FrequencyResponse as FrequencyResponse
from ._frf import frf as frf
from ._frf import modal_excitation as modal_excitation
from ._frf import pressure_frf as pressure_frf
from ._inlets import Bump as Bump
from ._inlets import Inlet as Inlet
from ._inlets import Release as Release
from ._inlets import Samples as Samples
from ._inlets import Sine as Sine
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

__version__ = "0.1.0"

"""efn_jax: a differentiable JAX model of a soft beam actuator with an embedded fluidic network."""

from ._modes import (
    EulerBernoulliBasis as EulerBernoulliBasis,
    cantilever_eigenvalues as cantilever_eigenvalues,
    mode_shape as mode_shape,
    pressure_mode as pressure_mode,
    pressure_wavenumbers as pressure_wavenumbers,
)

from ._params import (
    FLUID_PRESETS as FLUID_PRESETS,
    PAPER_QUOTED_TAU as PAPER_QUOTED_TAU,
    Actuator as Actuator,
    Fluid as Fluid,
    fluid as fluid,
    rectangular_channel_conductance as rectangular_channel_conductance,
)
from ._inlets import (
    Bump as Bump,
    Inlet as Inlet,
    Release as Release,
    Samples as Samples,
    Sine as Sine,
    SmoothedStep as SmoothedStep,
    Step as Step,
)
from ._layouts import (
    Chebyshev as Chebyshev,
    Layout as Layout,
    ModeIsolating as ModeIsolating,
    Sampled as Sampled,
    Segments as Segments,
    Uniform as Uniform,
)
from ._model import Coupling as Coupling, Model as Model
from ._frf import (
    FrequencyResponse as FrequencyResponse,
    frf as frf,
    modal_excitation as modal_excitation,
    pressure_frf as pressure_frf,
)
from ._pressure import (
    harmonic_pressure as harmonic_pressure,
    harmonic_pressure_series as harmonic_pressure_series,
    release_pressure as release_pressure,
    sine_pressure as sine_pressure,
    smoothed_step_pressure as smoothed_step_pressure,
    step_pressure as step_pressure,
)
from ._response import (
    METHODS as METHODS,
    Response as Response,
    pressure as pressure,
    response as response,
)

__version__ = "0.1.0"

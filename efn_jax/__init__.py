"""efn_jax: a differentiable JAX model of a soft beam actuator with an embedded fluidic network."""

import importlib
from typing import TYPE_CHECKING

from ._budget import ResourceError as ResourceError
from ._data import DataError as DataError
from ._data import FrequencyData as FrequencyData
from ._data import TimeSeries as TimeSeries
from ._data import read_data as read_data
from ._data import write_data as write_data
from ._fabrication import ChamberGeometry as ChamberGeometry
from ._fabrication import ChamberLayout as ChamberLayout
from ._fabrication import ChamberPattern as ChamberPattern
from ._fabrication import chamber_pattern as chamber_pattern
from ._fabrication import fabrication_loss as fabrication_loss
from ._fabrication import joint_budget as joint_budget
from ._fabrication import joint_chamber_pattern as joint_chamber_pattern
from ._fabrication import read_chamber_table as read_chamber_table
from ._fabrication import refine_pattern as refine_pattern
from ._files import write_atomic as write_atomic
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
from ._modes import BeamBasis as BeamBasis
from ._modes import EulerBernoulliBasis as EulerBernoulliBasis
from ._modes import cantilever_eigenvalues as cantilever_eigenvalues
from ._modes import mode_shape as mode_shape
from ._modes import pressure_mode as pressure_mode
from ._modes import pressure_wavenumbers as pressure_wavenumbers
from ._networks import NetworkFrequencyResponse as NetworkFrequencyResponse
from ._networks import NetworkResponse as NetworkResponse
from ._networks import Networks as Networks
from ._networks import network_energies as network_energies
from ._networks import network_frf as network_frf
from ._networks import network_modal_excitation as network_modal_excitation
from ._networks import network_response as network_response
from ._objectives import Eliminate as Eliminate
from ._objectives import Isolate as Isolate
from ._objectives import leakage as leakage
from ._objectives import verify_leakage as verify_leakage
from ._parametrisations import ChannelCounts as ChannelCounts
from ._parametrisations import SmoothChebyshev as SmoothChebyshev
from ._params import FLUID_PRESETS as FLUID_PRESETS
from ._params import PAPER_QUOTED_TAU as PAPER_QUOTED_TAU
from ._params import Actuator as Actuator
from ._params import Fluid as Fluid
from ._params import fluid as fluid
from ._params import rectangular_channel_conductance as rectangular_channel_conductance
from ._planner import Plan as Plan
from ._planner import plan as plan
from ._poles import PreparedModel as PreparedModel
from ._poles import prepare as prepare
from ._pressure import harmonic_pressure as harmonic_pressure
from ._pressure import harmonic_pressure_series as harmonic_pressure_series
from ._pressure import release_pressure as release_pressure
from ._pressure import sine_pressure as sine_pressure
from ._pressure import smoothed_step_pressure as smoothed_step_pressure
from ._pressure import step_pressure as step_pressure
from ._response import METHODS as METHODS
from ._response import pressure as pressure
from ._response import response as response
from ._shaping import MatchMagnitude as MatchMagnitude
from ._shaping import PeakAt as PeakAt
from ._sharding import batch_sharding as batch_sharding
from ._sharding import device_mesh as device_mesh
from ._sharding import sweep as sweep
from ._solution import FrequencyResponse as FrequencyResponse
from ._solution import Response as Response
from ._solution import TimeGrid as TimeGrid
from ._state_space import StateSpace as StateSpace
from ._state_space import state_space as state_space
from ._timoshenko import TimoshenkoBasis as TimoshenkoBasis
from ._timoshenko import cowper_shear_coefficient as cowper_shear_coefficient
from ._timoshenko import timoshenko_critical_frequency as timoshenko_critical_frequency
from ._timoshenko import timoshenko_frequencies as timoshenko_frequencies
from ._validate import error_line as error_line
from ._validity import LINEARITY_LIMITS as LINEARITY_LIMITS
from ._validity import Elastica as Elastica
from ._validity import LinearityReport as LinearityReport
from ._validity import beam_theory_error_estimate as beam_theory_error_estimate
from ._validity import elastica as elastica
from ._validity import linear_range as linear_range
from ._validity import linearity_report as linearity_report
from ._validity import static_linearity_report as static_linearity_report

if TYPE_CHECKING:
    from ._app import run_design_scene as run_design_scene
    from ._app import run_fit_scene as run_fit_scene
    from ._app import run_scene as run_scene
    from ._design import constrained_model as constrained_model
    from ._design import design as design
    from ._design import optimise as optimise
    from ._fit import FitResult as FitResult
    from ._fit import fit as fit
    from ._paper_figures import paper_figure_2 as paper_figure_2
    from ._paper_figures import paper_figure_3 as paper_figure_3
    from ._paper_figures import paper_figure_4_layout as paper_figure_4_layout
    from ._paper_figures import paper_figure_4a as paper_figure_4a
    from ._paper_figures import paper_figure_4b as paper_figure_4b
    from ._paper_figures import paper_figure_6 as paper_figure_6
    from ._plot import plot_frf as plot_frf
    from ._plot import plot_layout as plot_layout
    from ._plot import plot_pressure as plot_pressure
    from ._plot import plot_snapshots as plot_snapshots
    from ._plot import plot_step_responses as plot_step_responses
    from ._plot import plot_stepped_sine as plot_stepped_sine
    from ._plot import plot_time_response as plot_time_response
    from ._scene import load_scene as load_scene
    from ._schema import SceneError as SceneError
    from ._stroke import BoundedChebyshev as BoundedChebyshev
    from ._stroke import FrontPoint as FrontPoint
    from ._stroke import StrokeFloor as StrokeFloor
    from ._stroke import TanhChebyshev as TanhChebyshev
    from ._stroke import front_figure as front_figure
    from ._stroke import mode_isolating_reference as mode_isolating_reference
    from ._stroke import stroke_fraction as stroke_fraction
    from ._stroke import trace_front as trace_front
    from ._stroke import write_front as write_front

__version__ = "0.1.0"


# Design and stroke-aware fronts (optax), calibration (optimistix), the scene layer (TOML,
# files) and the figures (matplotlib) are imported on first use, so that ``import efn_jax`` does not pay for what it
# may never need.
_LAZY = {
    "load_scene": "._scene",
    "run_design_scene": "._app",
    "run_fit_scene": "._app",
    "run_scene": "._app",
    "SceneError": "._schema",
    "front_figure": "._stroke",
    "paper_figure_2": "._paper_figures",
    "paper_figure_3": "._paper_figures",
    "paper_figure_4_layout": "._paper_figures",
    "paper_figure_4a": "._paper_figures",
    "paper_figure_4b": "._paper_figures",
    "paper_figure_6": "._paper_figures",
    "plot_frf": "._plot",
    "plot_layout": "._plot",
    "plot_pressure": "._plot",
    "plot_snapshots": "._plot",
    "plot_step_responses": "._plot",
    "plot_stepped_sine": "._plot",
    "plot_time_response": "._plot",
    "constrained_model": "._design",
    "design": "._design",
    "optimise": "._design",
    "FitResult": "._fit",
    "fit": "._fit",
    "BoundedChebyshev": "._stroke",
    "FrontPoint": "._stroke",
    "StrokeFloor": "._stroke",
    "TanhChebyshev": "._stroke",
    "mode_isolating_reference": "._stroke",
    "stroke_fraction": "._stroke",
    "trace_front": "._stroke",
    "write_front": "._stroke",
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

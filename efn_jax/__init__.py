"""efn_jax: a differentiable JAX model of a soft beam actuator with an embedded fluidic network."""

import importlib
import importlib.metadata
from typing import TYPE_CHECKING

from ._analysis._planner import Plan as Plan
from ._analysis._planner import plan as plan
from ._analysis._validity import LINEARITY_LIMITS as LINEARITY_LIMITS
from ._analysis._validity import Elastica as Elastica
from ._analysis._validity import LinearityReport as LinearityReport
from ._analysis._validity import beam_theory_error_estimate as beam_theory_error_estimate
from ._analysis._validity import elastica as elastica
from ._analysis._validity import linear_range as linear_range
from ._analysis._validity import linearity_report as linearity_report
from ._analysis._validity import static_linearity_report as static_linearity_report
from ._core._inlets import Bump as Bump
from ._core._inlets import Inlet as Inlet
from ._core._inlets import Release as Release
from ._core._inlets import Samples as Samples
from ._core._inlets import Sine as Sine
from ._core._inlets import SmoothedRelease as SmoothedRelease
from ._core._inlets import SmoothedStep as SmoothedStep
from ._core._inlets import Step as Step
from ._core._layouts import Chebyshev as Chebyshev
from ._core._layouts import Layout as Layout
from ._core._layouts import ModeIsolating as ModeIsolating
from ._core._layouts import Sampled as Sampled
from ._core._layouts import Segments as Segments
from ._core._layouts import Uniform as Uniform
from ._core._model import Coupling as Coupling
from ._core._model import Model as Model
from ._core._modes import BeamBasis as BeamBasis
from ._core._modes import BeamTheory as BeamTheory
from ._core._modes import EulerBernoulli as EulerBernoulli
from ._core._modes import EulerBernoulliBasis as EulerBernoulliBasis
from ._core._modes import cantilever_eigenvalues as cantilever_eigenvalues
from ._core._modes import mode_shape as mode_shape
from ._core._modes import pressure_mode as pressure_mode
from ._core._modes import pressure_wavenumbers as pressure_wavenumbers
from ._core._params import FLUID_PRESETS as FLUID_PRESETS
from ._core._params import PAPER_QUOTED_TAU as PAPER_QUOTED_TAU
from ._core._params import Actuator as Actuator
from ._core._params import Fluid as Fluid
from ._core._params import fluid as fluid
from ._core._params import rectangular_channel_conductance as rectangular_channel_conductance
from ._core._pressure import harmonic_pressure as harmonic_pressure
from ._core._pressure import harmonic_pressure_series as harmonic_pressure_series
from ._core._pressure import release_pressure as release_pressure
from ._core._pressure import sine_pressure as sine_pressure
from ._core._pressure import smoothed_step_pressure as smoothed_step_pressure
from ._core._pressure import step_pressure as step_pressure
from ._core._resources import ResourceError as ResourceError
from ._core._solution import FrequencyResponse as FrequencyResponse
from ._core._solution import Response as Response
from ._core._solution import TimeGrid as TimeGrid
from ._core._timoshenko import Timoshenko as Timoshenko
from ._core._timoshenko import TimoshenkoBasis as TimoshenkoBasis
from ._core._timoshenko import cowper_shear_coefficient as cowper_shear_coefficient
from ._core._timoshenko import timoshenko_critical_frequency as timoshenko_critical_frequency
from ._core._timoshenko import timoshenko_frequencies as timoshenko_frequencies
from ._core._validate import error_line as error_line
from ._design._chamber_layouts import ChamberLayout as ChamberLayout
from ._design._chambers import ChamberGeometry as ChamberGeometry
from ._design._chambers import ChamberPattern as ChamberPattern
from ._design._fabrication import fabrication_loss as fabrication_loss
from ._design._fabrication import read_chamber_table as read_chamber_table
from ._design._networks import NetworkFrequencyResponse as NetworkFrequencyResponse
from ._design._networks import NetworkResponse as NetworkResponse
from ._design._networks import Networks as Networks
from ._design._networks import network_energies as network_energies
from ._design._networks import network_frf as network_frf
from ._design._networks import network_modal_excitation as network_modal_excitation
from ._design._networks import network_response as network_response
from ._design._objective import AbstractModalMeasure as AbstractModalMeasure
from ._design._objective import AbstractObjective as AbstractObjective
from ._design._objectives import Eliminate as Eliminate
from ._design._objectives import Isolate as Isolate
from ._design._objectives import leakage as leakage
from ._design._objectives import verify_leakage as verify_leakage
from ._design._parametrisations import AbstractParametrisation as AbstractParametrisation
from ._design._parametrisations import ChannelCounts as ChannelCounts
from ._design._parametrisations import SmoothChebyshev as SmoothChebyshev
from ._design._placement import chamber_pattern as chamber_pattern
from ._design._placement import joint_budget as joint_budget
from ._design._placement import joint_chamber_pattern as joint_chamber_pattern
from ._design._shaping import MatchMagnitude as MatchMagnitude
from ._design._shaping import PeakAt as PeakAt
from ._fit._data import DataError as DataError
from ._fit._data import FrequencyData as FrequencyData
from ._fit._data import TimeSeries as TimeSeries
from ._fit._data import read_data as read_data
from ._io._chamber_files import write_chamber_pattern as write_chamber_pattern
from ._io._data_files import write_data as write_data
from ._io._files import write_atomic as write_atomic
from ._solvers._closed import Closed as Closed
from ._solvers._fd import FD as FD
from ._solvers._frf import frf as frf
from ._solvers._frf import modal_excitation as modal_excitation
from ._solvers._frf import pressure_frf as pressure_frf
from ._solvers._lti import LTI as LTI
from ._solvers._methods import METHODS as METHODS
from ._solvers._ode import ODE as ODE
from ._solvers._pde import PDE as PDE
from ._solvers._poles import PreparedModel as PreparedModel
from ._solvers._poles import prepare as prepare
from ._solvers._response import pressure as pressure
from ._solvers._response import response as response
from ._solvers._sharding import batch_sharding as batch_sharding
from ._solvers._sharding import device_mesh as device_mesh
from ._solvers._sharding import sweep as sweep
from ._solvers._solver import Solver as Solver
from ._solvers._solver import Supports as Supports
from ._solvers._state_space import StateSpace as StateSpace
from ._solvers._state_space import state_space as state_space

if TYPE_CHECKING:
    from ._app._keys import SceneError as SceneError
    from ._app._paper_figures import paper_figure_2 as paper_figure_2
    from ._app._paper_figures import paper_figure_3 as paper_figure_3
    from ._app._paper_figures import paper_figure_4_layout as paper_figure_4_layout
    from ._app._paper_figures import paper_figure_4a as paper_figure_4a
    from ._app._paper_figures import paper_figure_4b as paper_figure_4b
    from ._app._paper_figures import paper_figure_6 as paper_figure_6
    from ._app._runs import run_design_scene as run_design_scene
    from ._app._runs import run_fit_scene as run_fit_scene
    from ._app._runs import run_scene as run_scene
    from ._app._scene import load_scene as load_scene
    from ._app._study_files import write_front as write_front
    from ._design._optimise import constrained_model as constrained_model
    from ._design._optimise import design as design
    from ._design._optimise import optimise as optimise
    from ._design._parametrisations import BoundedChebyshev as BoundedChebyshev
    from ._design._parametrisations import TanhChebyshev as TanhChebyshev
    from ._design._refine import refine_pattern as refine_pattern
    from ._design._stroke import FrontPoint as FrontPoint
    from ._design._stroke import StrokeFloor as StrokeFloor
    from ._design._stroke import mode_isolating_reference as mode_isolating_reference
    from ._design._stroke import stroke_fraction as stroke_fraction
    from ._design._stroke import trace_front as trace_front
    from ._fit._fit import FitResult as FitResult
    from ._fit._fit import fit as fit
    from ._io._fit_files import fit_figures as fit_figures
    from ._io._fit_files import write_fit as write_fit
    from ._io._fronts import front_figure as front_figure
    from ._io._plot import plot_frf as plot_frf
    from ._io._plot import plot_layout as plot_layout
    from ._io._plot import plot_pressure as plot_pressure
    from ._io._plot import plot_snapshots as plot_snapshots
    from ._io._plot import plot_step_responses as plot_step_responses
    from ._io._plot import plot_stepped_sine as plot_stepped_sine
    from ._io._plot import plot_time_response as plot_time_response

__version__ = importlib.metadata.version("efn_jax")


# Design and stroke-aware fronts (optax), calibration (optimistix), the scene layer (TOML,
# files) and the figures (matplotlib) are imported on first use, so that ``import efn_jax`` does not pay for what it
# may never need.
_LAZY = {
    "load_scene": "._app._scene",
    "run_design_scene": "._app._runs",
    "run_fit_scene": "._app._runs",
    "run_scene": "._app._runs",
    "SceneError": "._app._keys",
    "front_figure": "._io._fronts",
    "paper_figure_2": "._app._paper_figures",
    "paper_figure_3": "._app._paper_figures",
    "paper_figure_4_layout": "._app._paper_figures",
    "paper_figure_4a": "._app._paper_figures",
    "paper_figure_4b": "._app._paper_figures",
    "paper_figure_6": "._app._paper_figures",
    "plot_frf": "._io._plot",
    "plot_layout": "._io._plot",
    "plot_pressure": "._io._plot",
    "plot_snapshots": "._io._plot",
    "plot_step_responses": "._io._plot",
    "plot_stepped_sine": "._io._plot",
    "plot_time_response": "._io._plot",
    "constrained_model": "._design._optimise",
    "design": "._design._optimise",
    "optimise": "._design._optimise",
    "FitResult": "._fit._fit",
    "fit": "._fit._fit",
    "fit_figures": "._io._fit_files",
    "write_fit": "._io._fit_files",
    "BoundedChebyshev": "._design._parametrisations",
    "FrontPoint": "._design._stroke",
    "StrokeFloor": "._design._stroke",
    "TanhChebyshev": "._design._parametrisations",
    "mode_isolating_reference": "._design._stroke",
    "refine_pattern": "._design._refine",
    "stroke_fraction": "._design._stroke",
    "trace_front": "._design._stroke",
    "write_front": "._app._study_files",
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

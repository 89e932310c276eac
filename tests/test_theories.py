"""Beam theories as objects (efn_jax._core._modes.BeamTheory, _core._theories).

References: the theory objects against the string keywords they replace (the same basis and
the same outputs, bit for bit, since the string is parsed into the same object), the float64
spectra against the JAX bases (the same cached numpy roots), and a third theory registered in
a test, which must need nothing but its class and its registration.
"""

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax._core import _theories
from efn_jax._core._timoshenko import TimoshenkoBasis

R2, S2 = 3.0e-4, 1.05e-3
T = jnp.linspace(0.0, 4.0, 9)


def test_names_and_objects_build_the_same_model():
    by_name = ej.Model(
        tau=1e-2, zeta=0.1, n_modes=4, n_pressure_modes=8, beam="timoshenko",
        rotary_inertia=R2, shear_flexibility=S2,
    )  # fmt: skip
    by_object = ej.Model(
        tau=1e-2, zeta=0.1, n_modes=4, n_pressure_modes=8, beam=ej.Timoshenko(R2, S2)
    )
    assert by_name.beam == by_object.beam == ej.Timoshenko(R2, S2)
    assert hash(by_name.beam) == hash(ej.Timoshenko(R2, S2))
    assert by_name.beam != ej.Timoshenko(R2, 2 * S2) and by_name.beam != ej.EulerBernoulli()
    # static: the theory is in the treedef, not a leaf
    assert jax.tree_util.tree_structure(by_name) == jax.tree_util.tree_structure(by_object)
    assert (by_name.rotary_inertia, by_name.shear_flexibility) == (R2, S2)
    assert by_name.basis == TimoshenkoBasis(4, R2, S2)
    a = ej.response(by_name, ej.Step(1.0), T).deflection
    b = ej.response(by_object, ej.Step(1.0), T).deflection
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert ej.Model(tau=1.0, zeta=0.1).beam == ej.EulerBernoulli()
    assert str(by_name.beam) == "timoshenko" and by_name.beam.describe() == {
        "beam": "timoshenko",
        "rotary_inertia": R2,
        "shear_flexibility": S2,
    }


def test_replace_and_from_actuator_carry_the_theory():
    act = ej.Actuator.gamus2018()
    thick = ej.Model.from_actuator(act, "water", beam="timoshenko", n_modes=4)
    assert thick.beam == ej.Timoshenko.from_actuator(act) == ej.Timoshenko(**act.beam_parameters())
    assert ej.Model.from_actuator(act, "water", beam=ej.Timoshenko, n_modes=4).beam == thick.beam
    assert thick.replace(rotary_inertia=1e-4).beam == ej.Timoshenko(1e-4, thick.shear_flexibility)
    assert thick.replace(beam="euler-bernoulli").beam == ej.EulerBernoulli()
    assert thick.replace(n_modes=3).beam == thick.beam
    with pytest.raises(ValueError, match="needs beam='timoshenko'"):
        thick.replace(beam="euler-bernoulli", rotary_inertia=1e-3)


def test_parse_errors_name_the_keyword():
    with pytest.raises(ValueError, match=r"Model.beam must be one of \('euler-bernoulli', 'tim"):
        ej.Model(tau=1.0, zeta=0.1, beam="rayleigh")
    with pytest.raises(ValueError, match=r"^beam must be one of"):
        ej.Model.from_actuator(ej.Actuator.gamus2018(), "water", beam="thick")
    with pytest.raises(ValueError, match=r"Timoshenko.shear_flexibility must be finite and in"):
        ej.Timoshenko(R2, 2.0)
    with pytest.raises(TypeError, match="static configuration"):
        ej.Timoshenko(jnp.ones(2), S2)
    with pytest.raises(ValueError, match="in \\[1, 2000\\]"):
        ej.Model(tau=1.0, zeta=0.1, beam=ej.Timoshenko(R2, S2), n_modes=2001)


def test_float64_spectra_are_the_bases_spectra():
    for theory in (ej.EulerBernoulli(), ej.Timoshenko(R2, S2)):
        np.testing.assert_array_equal(
            theory.frequencies(7), np.asarray(theory.basis(7).frequencies(jnp.float64))
        )
    np.testing.assert_array_equal(
        ej.EulerBernoulli().frequencies(5), np.asarray(ej.cantilever_eigenvalues(5)) ** 2
    )
    assert ej.Timoshenko(R2, S2).simpler() == (ej.EulerBernoulli(),)
    assert ej.EulerBernoulli().rotation_is_slope and not ej.Timoshenko().rotation_is_slope


class Rayleigh(ej.BeamTheory):
    """A third theory for the test: rotary inertia without shear (the Timoshenko basis, s² = 0)."""

    rotary_inertia: float = eqx.field(static=True, default=0.0)

    name: ClassVar[str] = "rayleigh"
    title: ClassVar[str] = "Rayleigh"
    max_modes: ClassVar[int] = 2000
    fidelity: ClassVar[int] = 1
    rotation_is_slope: ClassVar[bool] = False

    def basis(self, n_modes):
        return TimoshenkoBasis(n_modes, self.rotary_inertia, 0.0)

    def frequencies(self, n_modes):
        return ej.timoshenko_frequencies(n_modes, self.rotary_inertia, 0.0)

    @classmethod
    def from_actuator(cls, actuator):
        return cls(actuator.beam_parameters()["rotary_inertia"])

    def simpler(self):
        return (ej.EulerBernoulli(),)


def test_a_third_theory_is_one_class_and_its_registration(monkeypatch):
    monkeypatch.setitem(_theories.BEAM_THEORIES, Rayleigh.name, Rayleigh)
    model = ej.Model(tau=1e-2, zeta=0.1, n_modes=4, n_pressure_modes=8, beam="rayleigh")
    assert model.beam == Rayleigh()
    rayleigh = model.replace(beam=Rayleigh(R2))
    same = model.replace(beam=ej.Timoshenko(R2, 0.0))
    a = ej.response(rayleigh, ej.Step(1.0), T).deflection
    b = ej.response(same, ej.Step(1.0), T).deflection
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # the planner estimates it against Euler–Bernoulli and names it
    p = ej.plan(rayleigh, ej.Step(1.0), np.linspace(0, 20, 201), tolerance=1e-12)
    assert p.beam == Rayleigh(R2) and p.beam_error > 0 and p.beam_reason.startswith("rayleigh")

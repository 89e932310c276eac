"""Evaluation at the cost of the poles: the model's outputs as a pole–residue sum.

The modal system of :mod:`efn_jax._system` has M real pressure poles ``μ_m = −λ_m`` and N
complex beam poles ``p_n = −ζ + i ω_d,n`` (with their conjugates). In its eigen-coordinates
every coordinate obeys ``z' = μ_z z + β_z u``, and every output at the requested points is

    y = Σ_m C^b_m b_m + Σ_n 2 Re(C^ξ_n ξ_n) + D u.

:class:`PreparedModel` holds the poles, the input coefficients ``β``, the output maps ``C`` and
the direct term ``D`` for one model and one set of output points — everything that does not
depend on the inlet or on the time/frequency grid. It is computed once (``prepare``) and reused
by every later call, which then pays only for its grid:

* **frequency response** ``H(iν) = D + Σ_z C_z β_z/(iν − μ_z)``: ``F·(M + 2N)`` complex
  divisions shared by all outputs and two real matrix products per pole family;
* **time response** for ``u = Re Σ_k c_k e^{s_k T}`` (steps, smoothed steps, sines, releases):

      y(T) = D u(T) + Re Σ_k c_k G(s_k) e^{s_k T} + Σ_z Q_z e^{μ_z T},
      G(s) = Σ_z C_z β_z/(s − μ_z),   Q_z = C_z (z_rest − β_z Σ_k c_k/(s_k − μ_z)),

  so a grid of ``n_T`` times costs ``n_T·(M + 2N)`` exponentials and one ``(n_T, M + 2N) @
  (M + 2N, O)`` product. On a uniform grid ``T_i = T_0 + (bB + j)Δ`` the exponentials factor as
  ``e^{μ(T_0 + bBΔ)} · e^{μ jΔ}``: ``(n_T/B + B)·(M + 2N)`` transcendental calls and one
  multiplication per entry (``B ≈ √n_T``). Long grids are evaluated in chunks so that memory
  stays ``O(chunk·(M + N) + n_T·O)``.

  When an inlet rate ``s_k`` (nearly) coincides with a pole — a smoothed step whose ``δ``
  equals ``τ/β_m²``, a sine at the resonance of an undamped beam — the two residues above
  become large and cancel. For every ``k`` the nearest pole of each family is therefore taken
  out of the residue sums and its contribution evaluated as the divided difference
  ``β c_k C (e^{s_k T} − e^{μT})/(s_k − μ)`` (``T e^{μT}`` in the confluent limit) by
  :func:`_divided_difference`. Every remaining pair is separated by at least
  half the spacing of the poles, so no residue is amplified by more than ~M.
* **first-order hold** (``lti``): the eigen-coordinates are propagated exactly between grid
  points and projected to the outputs inside the scan, so memory is ``O(G·O)``, not ``O(G·M)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core._inlets import Inlet
from .._core._model import Model
from .._core._solution import FrequencyResponse, Response, inlet_values
from .._core._system import _denominator_forms, _factorial, _series, phi1, phi2

__all__ = ["FIELDS", "FRF_FIELDS", "PreparedModel", "prepare"]

FIELDS = ("deflection", "elastic", "quasi_static", "pressure")
FRF_FIELDS = (*FIELDS, "modal")
# Entries of one exponential table (times × poles) evaluated at once; 2²¹ float64 = 16 MiB.
_TABLE_ENTRIES = 2**21


class PreparedModel(eqx.Module):
    """A model reduced to poles and residues at fixed output points (module docstring).

    Build it with :func:`efn_jax.prepare`; pass it wherever a :class:`~efn_jax.Model` is
    accepted by :func:`efn_jax.response` (methods ``closed`` and ``lti``), :func:`efn_jax.frf`
    (``pressure="modal"``) and :func:`efn_jax.modal_excitation`, to reuse the coupling, the
    output operators and the residues across calls.

    Attributes:
        model: the :class:`~efn_jax.Model` it was prepared from.
        X: output points, shape ``(P,)``.
        fields: the output fields it can evaluate (static), a subset of
            ``("deflection", "elastic", "quasi_static", "pressure", "modal")``.
        rates: pressure decay rates ``λ_m = β_m²/τ``, shape ``(M,)`` (poles ``−λ_m``).
        poles: beam poles ``p_n = −ζ + i sqrt(ω_n² − ζ²)``, shape ``(N,)`` complex.
        input_pressure: ``β^b_m = λ_m c_m``, shape ``(M,)``.
        input_beam: ``β^ξ_n``, shape ``(N,)`` complex.
        rest_pressure: pressure eigen-coordinates at rest under a unit inlet, ``(M,)``.
        rest_beam: beam eigen-coordinates at rest under a unit inlet, ``(N,)`` complex.
        rest_output: the outputs at rest under a unit inlet, without the direct term,
            ``(O,)``: what every response returns at ``T = 0`` (times the initial level).
        out_pressure: ``C^b``, shape ``(M, O)``; out_beam: ``C^ξ``, shape ``(N, O)`` complex;
        direct: ``D``, shape ``(O,)``. Columns: the fields' blocks of P (``modal``: N) columns.
        excitation_pressure: ``K j_nm``, shape ``(N, M)``; excitation_direct: ``K h_n``,
            shape ``(N,)`` — the modal excitation ``q_n = K(h_n u + Σ_m j_nm b_m)``.
    """

    model: Model
    X: jax.Array
    rates: jax.Array
    poles: jax.Array
    input_pressure: jax.Array
    input_beam: jax.Array
    rest_pressure: jax.Array
    rest_beam: jax.Array
    rest_output: jax.Array
    out_pressure: jax.Array
    out_beam: jax.Array
    direct: jax.Array
    excitation_pressure: jax.Array
    excitation_direct: jax.Array
    fields: tuple[str, ...] = eqx.field(static=True)
    columns: tuple[tuple[str, int, int], ...] = eqx.field(static=True)

    def split(self, values: jax.Array) -> dict[str, jax.Array | None]:
        """Split trailing output columns ``(..., O)`` into ``{field: (..., P or N)}``."""
        out = {name: values[..., start:stop] for name, start, stop in self.columns}
        if "deflection" in self.fields and "deflection" not in out:
            out["deflection"] = out["elastic"] + out["quasi_static"]
        return {name: out.get(name) for name in FRF_FIELDS}

    @property
    def n_outputs(self) -> int:
        return self.columns[-1][2]


def _column_plan(fields: tuple[str, ...], P: int, N: int) -> tuple[tuple[str, int, int], ...]:
    """Which column blocks to build: deflection comes free when both its parts are built."""
    derived = "deflection" in fields and "elastic" in fields and "quasi_static" in fields
    blocks, start = [], 0
    for name in FRF_FIELDS:
        if name not in fields or (name == "deflection" and derived):
            continue
        width = N if name == "modal" else P
        blocks.append((name, start, start + width))
        start += width
    return tuple(blocks)


def check_fields(
    fields: str | Iterable[str], allowed: tuple[str, ...] = FRF_FIELDS
) -> tuple[str, ...]:
    if isinstance(fields, str):
        fields = (fields,)
    fields = tuple(fields)
    bad = [f for f in fields if f not in allowed]
    if bad or not fields:
        raise ValueError(f"fields must be a non-empty subset of {allowed}, got {fields!r}")
    return tuple(f for f in allowed if f in fields)


def prepare(
    model: Model, X: ArrayLike = 1.0, fields: str | Iterable[str] = FRF_FIELDS
) -> PreparedModel:
    """Reduce a model to poles and residues at output points X, for repeated evaluation.

    The coupling (``g``, ``j``, ``h``), the output operators at X and the output maps are
    computed once; :func:`efn_jax.response` (``closed``, ``lti``), :func:`efn_jax.frf` and
    :func:`efn_jax.modal_excitation` accept the result in place of the model and then cost
    ``O((n_T or F)·(M + 2N)·P)`` per call. Works under ``jit``, ``vmap`` and ``grad``.

    Args:
        model: a :class:`~efn_jax.Model`.
        X: output points in ``[0, 1]``, scalar or ``(P,)`` (default: the tip).
        fields: output fields to prepare, any of ``"deflection"``, ``"elastic"``,
            ``"quasi_static"``, ``"pressure"``, ``"modal"`` (default: all). Fewer fields make
            every later evaluation cheaper; fields not prepared come back as ``None``.

    Returns:
        A :class:`PreparedModel`.

    Example:
        >>> import jax.numpy as jnp, efn_jax as ej
        >>> prepared = ej.prepare(ej.Model(tau=1e-2, zeta=0.11), X=1.0, fields="deflection")
        >>> tip = ej.response(prepared, ej.Step(1.0), jnp.linspace(0, 200, 201), fields="deflection").tip
        >>> round(float(tip[-1]), 6)  # settled at −K/2 (ζT = 22)
        -0.5
    """
    from .._core._model import Model
    from .._core._solution import prepare_points

    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    from .._core._resources import check_prepare

    X, fields = prepare_points(X), check_fields(fields)
    check_prepare(model, int(X.shape[0]), len(fields))
    return _prepare(model, X, fields, model.needs_run_time_checks())


@eqx.filter_jit
def _prepare(
    model: Model, X: jax.Array, fields: tuple[str, ...], checks: bool = True
) -> PreparedModel:
    return build_prepared(model, X, fields, checks)


def build_prepared(
    model: Model, X: jax.Array, fields: tuple[str, ...], checks: bool = True
) -> PreparedModel:
    """:func:`prepare` without input checks (traceable; ``X`` already a 1-D float array).

    ``checks``: attach run-time checks of the model's values (``Model.needs_run_time_checks``).
    """
    if checks:
        model = model.checked()
    rule = model.rule()
    if fields == ("modal",):  # the modal amplitudes need no operator at the points
        coupling, operators = model.coupling(rule), None
    else:
        coupling, operators = model.coupling_and_outputs(X, rule)
    K, zeta = model.gain, model.zeta
    omega, lam, c, h, j = coupling.omega, coupling.lam, coupling.c, coupling.h, coupling.j
    omega2 = omega**2
    N, P = omega.shape[0], X.shape[0]
    damped = jnp.sqrt(omega2 - zeta**2)
    pole = -zeta + 1j * damped
    inverse, rate, square, ratio = _denominator_forms(lam[None, :], zeta, omega2[:, None])  # (N, M)
    coupling_scale = -(omega2[:, None] * K) * j  # v_nm = coupling_scale · inverse
    # DiagonalSystem's eliminated beam r = a − V b, s = r': its input and rest state.
    v_lam_c = (coupling_scale * rate) @ c  # Σ_m v_nm λ_m c_m
    v_lam2_c = (coupling_scale * square) @ c  # Σ_m v_nm λ_m² c_m
    v_c = (coupling_scale * inverse) @ c
    r_in = -v_lam_c
    s_in = -omega2 * K * h + v_lam2_c
    input_beam = (s_in - jnp.conj(pole) * r_in) / (2j * damped)
    # Rest state under a unit inlet: b = c, a = −K g, a' = 0 → r = a − V c, s = V Λ c.
    rest_beam = (v_lam_c - jnp.conj(pole) * (-K * coupling.g - v_c)) / (2j * damped)
    # The elastic part sees a_n + q_n = 2 Re ξ_n + Σ_m (v_nm + K j_nm) b_m + K h_n u, and
    # v + K j = K j · λ(λ − 2ζ)/den.
    beam_from_pressure = K * j * ratio

    blocks = _column_plan(fields, P, N)
    out_b, out_xi, direct = [], [], []
    for name, _, _ in blocks:
        if name != "modal":
            assert operators is not None  # prepared for point fields
            psi, i2phi, d, sines = operators
        if name in ("elastic", "deflection"):
            cb = beam_from_pressure.T @ psi.T
            cx = psi.T + 0j
            dd = K * (psi @ h)
            if name == "deflection":
                cb = cb - K * d.T
                dd = dd - K * (i2phi - d @ c)
        elif name == "quasi_static":
            cb, cx, dd = -K * d.T, jnp.zeros((N, P), pole.dtype), -K * (i2phi - d @ c)
        elif name == "pressure":
            cb, cx, dd = sines.T, jnp.zeros((N, P), pole.dtype), 1.0 - sines @ c
        else:  # modal amplitudes A_n = a_n + q_n
            cb = beam_from_pressure.T
            cx = jnp.eye(N, dtype=pole.dtype)
            dd = K * h
        out_b.append(cb)
        out_xi.append(cx)
        direct.append(dd)
    out_pressure = jnp.concatenate(out_b, axis=1)
    out_beam = jnp.concatenate(out_xi, axis=1)
    return PreparedModel(
        model=model,
        X=X,
        rates=lam,
        poles=pole,
        input_pressure=lam * c,
        input_beam=input_beam,
        rest_pressure=c,
        rest_beam=rest_beam,
        rest_output=c @ out_pressure + 2.0 * jnp.real(rest_beam @ out_beam),
        out_pressure=out_pressure,
        out_beam=out_beam,
        direct=jnp.concatenate(direct),
        excitation_pressure=K * j,
        excitation_direct=K * h,
        fields=fields,
        columns=blocks,
    )


# -- frequency responses -------------------------------------------------------------------


def _pressure_transfer(rates: jax.Array, nu: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``λ/(λ + iν) = a − i b`` with ``a = 1/(1 + x²)``, ``b = x/(1 + x²)``, ``x = ν/λ``; ``(F, M)``.

    Written in ``x`` rather than as ``λ c/(λ + iν)``: the product ``λ · 1/(λ + iν)`` has a
    derivative in λ (hence in τ) made of two terms of size ``1/λ`` that cancel, and the
    cancellation, multiplied by ``dλ/dτ = −λ/τ``, is ``ε/τ`` — 6e4 in float32 at τ = 1e-12.
    ``x`` is clipped at ``√(max float)/2`` so that ``x²`` never overflows; beyond it ``a`` and
    ``b`` are below ``1e-154`` (float64) or ``1e-19`` (float32) of the static value, and the
    clipped values are as small. One division per entry (``x`` uses the rates' reciprocals).
    """
    big = math.sqrt(float(np.finfo(nu.dtype).max)) / 2.0
    x = jnp.minimum(nu[:, None] * (1.0 / rates)[None, :], big)
    a = 1.0 / (1.0 + x * x)
    return a, x * a


def _pressure_factor(s: jax.Array, rates: jax.Array, mask: jax.Array | None = None) -> jax.Array:
    """``ρ_m(s) = λ_m/(s + λ_m) = 1/(1 + s/λ_m)`` for complex s ``(K,)``, shape ``(K, M)``.

    The pressure coordinates are driven by ``β_m = λ_m c_m``, so every pressure residue is
    ``C c ρ(s)``; ρ in this form has a well-conditioned derivative in λ (see
    :func:`_pressure_transfer`). ``mask`` zeroes the pairs evaluated exactly elsewhere.
    """
    den = 1.0 + s[:, None] / rates[None, :]
    if mask is None:
        return 1.0 / den
    return jnp.where(mask, 0.0, 1.0 / jnp.where(mask, 1.0, den))


def _residue_rows(prepared: PreparedModel) -> jax.Array:
    """``[C^b c; Re(C^ξ β^ξ); Im(C^ξ β^ξ)]``, shape ``(M + 2N, O)`` real.

    With these rows every transfer sum is one real matrix product: for left factors
    ``ρ`` (pressure), ``a = 1/(s − p)`` and ``ā' = 1/(s − p̄)`` (beam),
    ``Σ ρ C^b c + Σ a R + Σ ā' R̄ = [ρ, a + ā', i(a − ā')] @ rows`` with ``R = C^ξ β^ξ``.
    """
    residues = prepared.out_beam * prepared.input_beam[:, None]
    kb = prepared.out_pressure * prepared.rest_pressure[:, None]
    return jnp.concatenate([kb, jnp.real(residues), jnp.imag(residues)], axis=0)


def _real_left_product(left: jax.Array, rows: jax.Array) -> jax.Array:
    """``left @ rows`` for complex ``left (K, Z)`` and real ``rows (Z, O)``: one real product."""
    K = left.shape[0]
    stacked = jnp.concatenate([jnp.real(left), jnp.imag(left)], axis=0) @ rows  # (2K, O)
    return stacked[:K] + 1j * stacked[K:]


def transfer(
    prepared: PreparedModel,
    s: jax.Array,
    exclude: tuple[jax.Array, jax.Array, jax.Array] | None = None,
) -> tuple[jax.Array, tuple[jax.Array, jax.Array, jax.Array]]:
    """``G(s) = Σ_z C_z β_z/(s − μ_z)`` at complex points s ``(K,)``, shape ``(K, O)``.

    The pressure part is ``Σ_m C^b_m c_m ρ_m(s)`` (:func:`_pressure_factor`); the second
    return value holds ``(ρ, 1/(s − p), 1/(s − p̄))``.

    ``exclude``: optional one-hot masks ``(mask_pressure (K, M), mask_beam (K, N),
    mask_conjugate (K, N))`` of pole pairs left out of the sum (evaluated exactly elsewhere).
    """
    rho = _pressure_factor(s, prepared.rates, None if exclude is None else exclude[0])
    s = s[:, None]
    den_x = s - prepared.poles[None, :]
    den_c = s - jnp.conj(prepared.poles)[None, :]
    if exclude is None:
        inv_x, inv_c = 1.0 / den_x, 1.0 / den_c
    else:
        _, mx, mc = exclude
        inv_x = jnp.where(mx, 0.0, 1.0 / jnp.where(mx, 1.0, den_x))
        inv_c = jnp.where(mc, 0.0, 1.0 / jnp.where(mc, 1.0, den_c))
    left = jnp.concatenate([rho, inv_x + inv_c, 1j * (inv_x - inv_c)], axis=1)
    return _real_left_product(left, _residue_rows(prepared)), (rho, inv_x, inv_c)


def _beam_transfer(
    zeta: jax.Array, damped: jax.Array, nu: jax.Array
) -> tuple[tuple[jax.Array, jax.Array], tuple[jax.Array, jax.Array]]:
    """``1/(iν − p) + 1/(iν − p̄)`` and ``i(1/(iν − p) − 1/(iν − p̄))``, real and imaginary
    parts, each ``(F, N)``, for ``p_n = −ζ_n + i ω_d,n`` (real arithmetic; ζ, ω_d ``(N,)``)."""
    minus = nu[:, None] - damped[None, :]
    plus = nu[:, None] + damped[None, :]
    zeta = zeta[None, :]
    inv_minus = 1.0 / (zeta * zeta + minus * minus)
    inv_plus = 1.0 / (zeta * zeta + plus * plus)
    # 1/(ζ + i(ν ∓ ω_d)) = (ζ − i(ν ∓ ω_d))/(ζ² + (ν ∓ ω_d)²)
    x_re, x_im = zeta * inv_minus, -minus * inv_minus
    c_re, c_im = zeta * inv_plus, -plus * inv_plus
    return (x_re + c_re, x_im + c_im), (-(x_im - c_im), x_re - c_re)


def evaluate_frf(prepared: PreparedModel, nu: jax.Array) -> jax.Array:
    """``H(iν)`` at every output column, shape ``(F, O)`` complex (module docstring).

    Real arithmetic throughout: the pressure factors ``a − ib`` (:func:`_pressure_transfer`) and
    the beam pair sums (:func:`_beam_transfer`) meet the rows of :func:`_residue_rows` in six
    real products. (One product of the stacked ``(2F, M + 2N)`` factors is 1.6× slower on CPU:
    the concatenated operand is materialised.)
    """
    re_w, im_w = _pressure_transfer(prepared.rates, nu)
    zeta = -jnp.real(prepared.poles)
    damped = jnp.imag(prepared.poles)
    (sum_re, sum_im), (diff_re, diff_im) = _beam_transfer(zeta, damped, nu)
    rows = _residue_rows(prepared)
    M, N = prepared.rates.shape[0], prepared.poles.shape[0]
    kb, x_re, x_im = rows[:M], rows[M : M + N], rows[M + N :]
    real = re_w @ kb + sum_re @ x_re + diff_re @ x_im
    imag = sum_im @ x_re + diff_im @ x_im - im_w @ kb
    return prepared.direct[None, :] + (real + 1j * imag)


def excitation_frf(prepared: PreparedModel, nu: jax.Array) -> jax.Array:
    """Modal excitation ``q_n(ν) = K(h_n + Σ_m j_nm b_m(ν))``, ``b_m = λ_m c_m/(λ_m + iν)``."""
    re_w, im_w = _pressure_transfer(prepared.rates, nu)
    b_re = re_w * prepared.rest_pressure[None, :]
    b_im = -im_w * prepared.rest_pressure[None, :]
    jT = prepared.excitation_pressure.T
    return prepared.excitation_direct[None, :] + b_re @ jT + 1j * (b_im @ jT)


# -- time responses ------------------------------------------------------------------------


def _exponential_factors(mu_real: jax.Array, mu_complex: jax.Array, times: jax.Array) -> jax.Array:
    """Columns ``[e^{μ_r t}, Re e^{μ_c t}, Im e^{μ_c t}]`` at times ``(k,)``, shape ``(k, Z)``.

    Complex poles are evaluated in real arithmetic (amplitude ``e^{Re μ t}`` times the cosine
    and sine of ``Im μ t``): XLA's complex elementwise kernels on CPU are several times slower.
    """
    t = times[:, None]
    amplitude = jnp.exp(jnp.real(mu_complex)[None, :] * t)
    phase = jnp.imag(mu_complex)[None, :] * t
    return jnp.concatenate(
        [jnp.exp(mu_real[None, :] * t), amplitude * jnp.cos(phase), amplitude * jnp.sin(phase)],
        axis=1,
    )


def _outer_weights(
    mu_real: jax.Array,
    mu_complex: jax.Array,
    weights_real: jax.Array,
    weights_complex: jax.Array,
    times: jax.Array,
) -> jax.Array:
    """``[w_r e^{μ_r t}, 2 Re(w_c e^{μ_c t}), −2 Im(w_c e^{μ_c t})]``, shape ``(k, Z, O)``.

    With the right factor ``[e^{μ_r s}, Re e^{μ_c s}, Im e^{μ_c s}]`` its contraction over Z is
    ``Σ w_r e^{μ_r(t + s)} + 2 Re Σ w_c e^{μ_c(t + s)}``.
    """
    t = times[:, None]
    real = jnp.exp(mu_real[None, :] * t)[:, :, None] * weights_real[None]
    amplitude = jnp.exp(jnp.real(mu_complex)[None, :] * t)
    phase = jnp.imag(mu_complex)[None, :] * t
    cos = (amplitude * jnp.cos(phase))[:, :, None]
    sin = (amplitude * jnp.sin(phase))[:, :, None]
    w_re, w_im = jnp.real(weights_complex)[None], jnp.imag(weights_complex)[None]
    return jnp.concatenate(
        [real, 2.0 * (cos * w_re - sin * w_im), -2.0 * (cos * w_im + sin * w_re)], axis=1
    )


def _pole_sum(
    mu_real: jax.Array,
    weights_real: jax.Array,
    mu_complex: jax.Array,
    weights_complex: jax.Array,
    T: jax.Array,
    uniform: bool,
) -> jax.Array:
    """``Σ_m w_m e^{μ_m T} + 2 Re Σ_n w_n e^{μ_n T}`` over real and complex poles, ``(n_T, O)``.

    On a uniform grid ``T_i = T_0 + (bJ + j)Δ`` the sum factors through
    ``e^{μ T_i} = e^{μ(T_0 + bJΔ)} · e^{μ jΔ}``:

        y[bJ + j] = Σ_z (w_z e^{μ_z(T_0 + bJΔ)}) · e^{μ_z jΔ},

    one matrix product ``(n_b, Z, O) × (J, Z)``: ``n_T·Z·O`` multiply–adds, the operation-count
    bound, from only ``(n_b + J)·Z`` exponentials (``J ≈ √n_T``) and with no ``(n_T, Z)`` table.
    Every pole has ``Re μ ≤ 0`` and both factors are taken at non-negative times, so neither
    overflows and each term carries two roundings. Other grids evaluate the ``(n_T, Z)`` table
    directly. Both are processed in chunks of at most ``_TABLE_ENTRIES`` table entries, so
    memory stays ``O(_TABLE_ENTRIES + n_T·O)``.
    """
    n = T.shape[0]
    width = mu_real.shape[0] + 2 * mu_complex.shape[0]
    outputs = weights_real.shape[1]
    if uniform and n >= 4:
        inner = math.isqrt(n - 1) + 1
        n_outer = -(-n // inner)
        start = T[0]
        step = (T[-1] - T[0]) / (n - 1)
        right = _exponential_factors(mu_real, mu_complex, step * jnp.arange(inner, dtype=T.dtype))
        per_chunk = max(1, min(n_outer, _TABLE_ENTRIES // max(width * outputs, 1)))
        n_chunks = -(-n_outer // per_chunk)

        def chunk(index: ArrayLike) -> jax.Array:
            blocks = index * per_chunk + jnp.arange(per_chunk, dtype=T.dtype)
            left = _outer_weights(
                mu_real, mu_complex, weights_real, weights_complex, start + (step * inner) * blocks
            )
            return jnp.einsum("kzo,jz->kjo", left, right)  # (blocks, J, O)

        out = chunk(0) if n_chunks == 1 else jax.lax.map(chunk, jnp.arange(n_chunks))
        return out.reshape(-1, outputs)[:n]
    weights = jnp.concatenate(
        [weights_real, 2.0 * jnp.real(weights_complex), -2.0 * jnp.imag(weights_complex)], axis=0
    )
    per_chunk = n if n * width <= _TABLE_ENTRIES else max(1, _TABLE_ENTRIES // max(width, 1))
    n_chunks = -(-n // per_chunk)
    if n_chunks == 1:
        return _exponential_factors(mu_real, mu_complex, T) @ weights
    padded = jnp.concatenate([T, jnp.broadcast_to(T[-1], (n_chunks * per_chunk - n,))])

    def direct(index: jax.Array) -> jax.Array:
        times = jax.lax.dynamic_slice_in_dim(padded, index * per_chunk, per_chunk)
        return _exponential_factors(mu_real, mu_complex, times) @ weights

    chunks: jax.Array = jax.lax.map(direct, jnp.arange(n_chunks))
    return chunks.reshape(-1, outputs)[:n]


def _exp_table(mu: jax.Array, T: jax.Array) -> jax.Array:
    """``e^{μ_k T_i}``, shape ``(n_T, K)``, for a few rates ``μ (K,)`` (real or complex).

    Evaluated directly, not by the uniform-grid factorisation of :func:`_pole_sum`: these
    columns carry the confluent terms ``T e^{μT}``, which multiply the exponential's rounding
    by T, and the factorised product (two rounded phases) then differs from the full-state
    evaluation by ~1e-11 at T = 200 on an undamped resonance (measured; 8e-14 directly).
    """
    return jnp.exp(T[:, None] * mu[None, :])


def _phi1_series(z: jax.Array) -> jax.Array:
    """``φ₁(z)`` by its Taylor series, for ``|z| < 0.1`` only (error < 2e-20 there)."""
    return _series(z, [1.0 / _factorial(k + 1) for k in range(11)])


def _divided_difference(
    s: jax.Array,
    mu: jax.Array,
    exp_s: jax.Array,
    exp_mu: jax.Array,
    T: jax.Array,
    scale: jax.Array | None = None,
) -> jax.Array:
    """``(e^{sT} − e^{μT})/(s − μ)`` from the tables ``exp_s``, ``exp_mu`` ``(n_T, K)``.

    ``T e^{μT} φ₁((s − μ)T)`` where ``|(s − μ)T| < 0.1`` (no cancellation); ``scale``
    (the pressure rate λ, with ``μ = −λ``) returns ``λ`` times it written as
    ``(e^{sT} − e^{μT})/(1 + s/λ)`` — λ never multiplies a ``1/(s + λ)`` (see
    :func:`_pressure_transfer`). Both branches are evaluated at safe arguments (finite
    gradients).
    """
    w = (s - mu)[None, :] * T[:, None]
    small = jnp.abs(w) < 0.1
    if scale is None:
        den = jnp.where(small, 1.0, (s - mu)[None, :])
        near_factor = T[:, None]
    else:
        den = jnp.where(small, 1.0, (1.0 + s / scale)[None, :])
        near_factor = scale[None, :] * T[:, None]
    far = (exp_s - exp_mu) / den
    near = near_factor * exp_mu * _phi1_series(jnp.where(small, w, 0.0))
    return jnp.where(small, near, far)


def _nearest(values: jax.Array, poles: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Index ``(K,)`` and one-hot mask ``(K, Z)`` of the pole nearest to each value."""
    index = jnp.argmin(jnp.abs(values[:, None] - poles[None, :]), axis=1)
    return index, jnp.arange(poles.shape[0])[None, :] == index[:, None]


def evaluate_exponential(
    prepared: PreparedModel,
    terms: tuple[jax.Array, jax.Array],
    level: ArrayLike,
    T: jax.Array,
    uniform: bool,
) -> jax.Array:
    """Outputs ``(n_T, O)`` for ``u = Re Σ_k c_k e^{s_k T}`` (``T > 0``) from rest at ``level``.

    Excludes the direct term ``D u(T)`` (added by the caller with the rest convention at
    ``T = 0``). Module docstring: residues, nearest-pole divided differences, pole sums. Three
    real matrix products: the transfer function at the inlet rates, the pole sum
    (:func:`_pole_sum`) and the ``(n_T, 8K)`` table of the inlet's own exponentials and the
    excluded pairs.
    """
    coefficients, rates = terms
    dtype = T.dtype
    cdtype = jnp.result_type(dtype, 1j)
    coefficients = jnp.asarray(coefficients, cdtype)
    rates = jnp.asarray(rates, cdtype)
    level = jnp.asarray(level, dtype)
    index_b, mask_b = _nearest(rates, -prepared.rates.astype(cdtype))
    index_x, mask_x = _nearest(rates, prepared.poles)
    index_c, mask_c = _nearest(rates, jnp.conj(prepared.poles))
    G, (rho, inv_x, inv_c) = transfer(prepared, rates, (mask_b, mask_x, mask_c))
    beta_x = prepared.input_beam
    # Coefficients of the free exponentials e^{μ_z T}.
    c = prepared.rest_pressure
    k = coefficients[:, None]
    q_b = level * c - c * jnp.real(jnp.sum(k * rho, axis=0))
    q_x = level * prepared.rest_beam - beta_x * jnp.sum(
        (k / 2) * inv_x + (jnp.conj(k) / 2) * jnp.conj(inv_c), axis=0
    )
    y = _pole_sum(
        -prepared.rates,
        prepared.out_pressure * q_b[:, None],
        prepared.poles,
        prepared.out_beam * q_x[:, None],
        T,
        uniform,
    )
    # The inlet's exponentials (weights c_k G(s_k)) and the pairs taken out of the residue
    # sums, as exact divided differences ``β c_k C (e^{s_k T} − e^{μT})/(s_k − μ)``; for the
    # beam pairs 2 Re(E c_k/2 C β) = Re(E c_k C β).
    near_b = prepared.rates[index_b]  # (K,) the excluded pressure rate λ of each k
    near_x = prepared.poles[index_x]
    near_c = prepared.poles[index_c]  # the pole p_n whose conjugate is nearest
    residues = prepared.out_beam * beta_x[:, None]
    exp_s = _exp_table(rates, T)
    exp_b = _exp_table(-near_b, T).astype(cdtype)
    table = jnp.concatenate(
        [
            exp_s,
            _divided_difference(rates, -near_b + 0j, exp_s, exp_b, T, scale=near_b),
            _divided_difference(rates, near_x, exp_s, _exp_table(near_x, T), T),
            _divided_difference(jnp.conj(rates), near_c, jnp.conj(exp_s), _exp_table(near_c, T), T),
        ],
        axis=1,
    )  # (n_T, 4K) complex
    weights = jnp.concatenate(
        [
            k * G,
            k * (prepared.out_pressure * c[:, None])[index_b],
            k * residues[index_x],
            jnp.conj(k) * residues[index_c],
        ],
        axis=0,
    )  # (4K, O) complex
    real_table = jnp.concatenate([jnp.real(table), jnp.imag(table)], axis=1)
    real_weights = jnp.concatenate([jnp.real(weights), -jnp.imag(weights)], axis=0)
    return y + real_table @ real_weights


def evaluate_hold(prepared: PreparedModel, grid: jax.Array, u: jax.Array) -> jax.Array:
    """Outputs ``(G, O)`` on ``grid`` for ``u`` linear between grid points (first-order hold).

    ``u[0]`` continues the rest state. The eigen-coordinates are propagated exactly and
    projected inside the scan, so nothing of size ``G × M`` is stored.
    """
    b0 = u[0] * prepared.rest_pressure
    xi0 = u[0] * prepared.rest_beam
    c, beta_x = prepared.rest_pressure, prepared.input_beam
    out_b, out_x, direct = prepared.out_pressure, prepared.out_beam, prepared.direct

    def output(b: jax.Array, xi: jax.Array, value: jax.Array) -> jax.Array:
        return (
            b @ out_b
            + 2.0 * (jnp.real(xi) @ jnp.real(out_x) - jnp.imag(xi) @ jnp.imag(out_x))
            + direct * value
        )

    def step(
        carry: tuple[jax.Array, jax.Array], interval: tuple[jax.Array, jax.Array, jax.Array]
    ) -> tuple[tuple[jax.Array, jax.Array], jax.Array]:
        b, xi = carry
        dt, u0, u1 = interval
        zb = -prepared.rates * dt
        # β dt φ₁(z) = −c z φ₁(z) = −c expm1(z) and β dt φ₂(z) = −c (φ₁(z) − 1), z = −λΔ:
        # λ is never multiplied into a φ that carries 1/λ (see _pressure_transfer).
        b = jnp.exp(zb) * b - c * (u0 * jnp.expm1(zb) + (u1 - u0) * (phi1(zb) - 1.0))
        zx = prepared.poles * dt
        xi = jnp.exp(zx) * xi + beta_x * dt * (u0 * phi1(zx) + (u1 - u0) * phi2(zx))
        return (b, xi), output(b, xi, u1)

    intervals = (grid[1:] - grid[:-1], u[:-1], u[1:])
    ys: jax.Array
    _, ys = jax.lax.scan(step, (b0, xi0), intervals)
    return jnp.concatenate([output(b0, xi0, u[0])[None], ys])


def response_from_columns(
    prepared: PreparedModel, T: jax.Array, columns: jax.Array, method: str
) -> Response:
    fields = prepared.split(columns)
    return Response(
        T,
        prepared.X,
        fields["deflection"],
        fields["elastic"],
        fields["quasi_static"],
        fields["pressure"],
        method=method,
    )


def frf_from_columns(
    prepared: PreparedModel, nu: jax.Array, columns: jax.Array
) -> FrequencyResponse:
    fields = prepared.split(columns)
    return FrequencyResponse(
        nu,
        prepared.X,
        fields["deflection"],
        fields["elastic"],
        fields["quasi_static"],
        fields["pressure"],
        fields["modal"],
    )


def closed_columns(prepared: PreparedModel, inlet: Inlet, T: jax.Array, uniform: bool) -> jax.Array:
    """All output columns ``(n_T, O)`` of the closed form, including ``D u(T)``."""
    level = jnp.asarray(inlet.initial_level, T.dtype)
    terms = inlet.exponential_terms()
    assert terms is not None  # the caller (Closed.solve) checked inlet.is_exponential
    y = evaluate_exponential(prepared, terms, level, T, uniform)
    # At T = 0 the state is the rest state exactly (the residue sums reproduce it only to
    # rounding): D(X, 0) = 0 after a step, bit for bit.
    y = jnp.where((T == 0)[:, None], level * prepared.rest_output[None, :], y)
    u = inlet_values(inlet, T)
    return y + u[:, None] * prepared.direct[None, :]

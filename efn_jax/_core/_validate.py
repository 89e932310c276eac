"""Input checks shared by the public API.

Checks run on concrete values only: inside ``jit``/``grad`` the arguments are tracers whose
values are unknown, and the public entry points have already checked them before tracing.
"""

from __future__ import annotations

import contextlib
import contextvars
import difflib
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import jax
import numpy as np

__all__ = [
    "check_final",
    "check_positive",
    "check_range",
    "check_real",
    "check_time_grid",
    "checked_inputs",
    "error_line",
    "inputs_checked",
    "is_concrete",
    "real_array",
    "runtime_message",
    "static_float",
    "suggest",
]


def is_concrete(*values: object) -> bool:
    """True when no argument is a JAX tracer (so its value can be inspected)."""
    return not any(isinstance(v, jax.core.Tracer) for v in values)


# Set by checked_inputs(): the model being traced was checked eagerly by its caller.
_INPUTS_CHECKED = contextvars.ContextVar("efn_jax_inputs_checked", default=False)


@contextlib.contextmanager
def checked_inputs() -> Iterator[None]:
    """Within this block, traced models are taken as already checked (no run-time checks).

    For efn_jax's own code that traces a model it has checked eagerly (``efn-jax run`` fuses a
    scene's outputs into one function of the model). The run-time checks are
    :func:`equinox.error_if` host callbacks, and JAX never writes an executable with a host
    callback to its persistent compilation cache; without them the run's program is served
    from the cache on the next run. Entry points read the flag when called and pass it to
    their compiled functions as a static argument, so a compiled function traced here is never
    reused for a call that needs the checks.
    """
    token = _INPUTS_CHECKED.set(True)
    try:
        yield
    finally:
        _INPUTS_CHECKED.reset(token)


def inputs_checked() -> bool:
    """Whether the caller is inside :func:`checked_inputs`."""
    return _INPUTS_CHECKED.get()


# -- run-time checks (traced values) ----------------------------------------------------------
#: Every message a run-time check (``equinox.error_if``) of efn_jax can raise, registered when
#: the check is traced: :func:`error_line` finds exactly these lines in an error's text.
_RUNTIME_MESSAGES: set[str] = set()


def runtime_message(message: str) -> str:
    """Register ``message`` (one line) as the message of a run-time check and return it."""
    if "\n" in message:
        raise AssertionError(f"a run-time check's message must be one line: {message!r}")
    _RUNTIME_MESSAGES.add(message)
    return message


def error_line(error: BaseException) -> str | None:
    """The one-line message of an efn_jax run-time check in ``error``, else ``None``.

    Under ``jax.jit`` an invalid traced value (``Model(tau=tau)`` with τ = −1 inside the
    user's own ``jit``) fails at run time in an :func:`equinox.error_if` host callback, and
    JAX reports it as a ``jax.errors.JaxRuntimeError`` whose text jaxlib composes itself: it
    begins ``INTERNAL: CpuCallback error calling callback: Traceback (most recent call
    last):`` and buries the check's message among the frames; under ``equinox.filter_jit`` it
    is an ``equinox.EquinoxRuntimeError`` that begins with a stack banner. Neither first line
    can be set by the library, so this returns the line that matters: the parameter, what was
    wrong with its value and the allowed range, e.g. ``Model.tau must be finite and in (0.0,
    inf), got a value <= 0.0 (traced)``.

    Args:
        error: any exception (typically ``jax.errors.JaxRuntimeError`` or
            ``equinox.EquinoxRuntimeError``).

    Returns:
        The check's message, or ``None`` when ``error`` comes from no efn_jax run-time check.

    Example:
        >>> import jax, efn_jax as ej
        >>> def tip(tau):
        ...     model = ej.Model(tau=tau, zeta=0.1, n_modes=4, n_pressure_modes=8)
        ...     return ej.response(model, ej.Step(1.0), 1.0).tip
        >>> try:
        ...     jax.jit(tip)(-1.0)
        ... except Exception as error:
        ...     print(ej.error_line(error))
        Model.tau must be finite and in (0.0, inf), got a value <= 0.0 (traced)
    """
    text = str(error)
    found = [m for m in _RUNTIME_MESSAGES if m in text]
    if not found:
        return None
    # The message that appears first (an error's own line precedes any banner); of messages
    # that start at the same place, the longest (one may be a prefix of another).
    return min(found, key=lambda m: (text.index(m), -len(m)))


def _as_float_array(name: str, value: object) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    return array


def _describe(array: np.ndarray) -> float | list[Any]:
    return float(array) if array.ndim == 0 else array.tolist()


def check_real(name: str, value: object, shape: Sequence[int] | None = ()) -> None:
    """Raise unless ``value`` is finite real with the given shape (``None``: any shape)."""
    if not is_concrete(value):
        return
    array = _as_float_array(name, value)
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {_describe(array)}")


def check_positive(
    name: str, value: object, what: str = "a positive number", shape: Sequence[int] | None = ()
) -> None:
    """Raise unless ``value`` is finite and ``> 0``."""
    if not is_concrete(value):
        return
    array = _as_float_array(name, value)
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")
    if not (np.all(np.isfinite(array)) and np.all(array > 0)):
        raise ValueError(f"{name} must be {what} (finite, > 0), got {_describe(array)}")


def check_range(
    name: str,
    value: object,
    low: float = -np.inf,
    high: float = np.inf,
    *,
    closed_low: bool = True,
    closed_high: bool = True,
    shape: Sequence[int] | None = (),
) -> None:
    """Raise unless every entry of ``value`` is finite and lies in the stated interval."""
    if not is_concrete(value):
        return
    array = _as_float_array(name, value)
    if shape is not None and array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")
    ok = np.isfinite(array)
    ok &= (array >= low) if closed_low else (array > low)
    ok &= (array <= high) if closed_high else (array < high)
    if not np.all(ok):
        interval = f"{'[' if closed_low else '('}{low}, {high}{']' if closed_high else ')'}"
        raise ValueError(f"{name} must be finite and in {interval}, got {_describe(array)}")


def check_time_grid(name: str, T: object) -> np.ndarray:
    """Check a 1-D grid of finite, non-decreasing, non-negative times; return it as numpy."""
    array = _as_float_array(name, T)
    if array.ndim == 0:
        array = array[None]
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array of times, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite; entry {int(np.argmin(np.isfinite(array)))}")
    if np.any(array < 0):
        raise ValueError(
            f"{name} must be >= 0 (the inlet starts at T = 0), got {float(array.min())!r}"
        )
    if np.any(np.diff(array) < 0):
        raise ValueError(f"{name} must be non-decreasing")
    return array


def suggest(
    word: object, options: Iterable[object], cutoff: float = 0.6, form: str = "{!r}"
) -> str:
    """`` (did you mean 'x'?)`` for the option nearest to ``word`` (or a case variant), else ``""``.

    Example:
        >>> suggest("stpe", ["step", "sine"])
        " (did you mean 'step'?)"
    """
    options = [str(o) for o in options]
    word = str(word)
    close = difflib.get_close_matches(word, options, n=1, cutoff=cutoff)
    if not close:
        close = [o for o in options if o.lower() == word.lower()]
    return f" (did you mean {form.format(close[0])}?)" if close else ""


def real_array(qualified_name: str) -> Callable[[Any], Any]:
    """An ``eqx.field`` converter to a floating JAX array that names the field on bad input.

    ``Step("a")`` then raises ``TypeError: Step.amplitude must be a real number, got 'a'``
    instead of JAX's anonymous conversion error. Tracers pass through unchanged.
    """

    def convert(value: Any) -> Any:
        if not is_concrete(value):
            return value
        if isinstance(value, str | bytes | bool | np.bool_) or value is None:
            raise TypeError(f"{qualified_name} must be a real number, got {value!r}")
        try:
            array = jax.numpy.asarray(value)
        except (TypeError, ValueError):
            raise TypeError(f"{qualified_name} must be a real number, got {value!r}") from None
        if not (
            jax.numpy.issubdtype(array.dtype, jax.numpy.floating)
            or jax.numpy.issubdtype(array.dtype, jax.numpy.integer)
        ):
            raise TypeError(f"{qualified_name} must be real, got dtype {array.dtype}")
        if not jax.numpy.issubdtype(array.dtype, jax.numpy.floating):
            array = array.astype(jax.numpy.result_type(float))
        return array

    return convert


def static_float(value: object) -> float:
    """An ``eqx.field`` converter for static configuration: a concrete real number as a float.

    Static fields are hashed into the pytree structure, so they must be python numbers; a
    concrete 0-d array is accepted and converted, anything else (a tracer, a string, a bool)
    is refused.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        if isinstance(value, jax.Array | np.ndarray) and np.ndim(value) == 0 and is_concrete(value):
            return float(value)
        raise TypeError(f"expected a real number (static configuration), got {value!r}")
    return float(value)


def check_final(cls: type, root: type) -> None:
    """Refuse a subclass of a concrete (final) subclass of ``root`` (equinox's abstract/final
    pattern: only abstract classes are subclassed; concrete ones are final).

    Called from ``root.__init_subclass__``.
    """
    for base in cls.__mro__[1:]:
        if base is root or not (isinstance(base, type) and issubclass(base, root)):
            continue
        if not getattr(base, "__abstractmethods__", None):
            raise TypeError(
                f"{base.__name__} is final (a concrete {root.__name__}); subclass "
                f"{root.__name__} instead and implement its abstract methods"
            )

"""The kinds of a scene's ``[inlet]`` and ``[layout]``: one registration table per family.

A *kind* is a value of a table's ``kind`` key (``[inlet] kind = "bump"``). Its :class:`Kind`
entry is everything the scene layer knows about it: the keys it reads (their :class:`Key`
specs), the keys it needs, the pairs of keys of which one may be given, the keys that need a
physical ``[actuator]``, its own extra checks, the defaults it fills in, and how the checked
table becomes a library object. A :class:`KindTable` holds one family: :data:`INLETS` and
:data:`LAYOUTS`. The schema reads its ``[inlet]``/``[layout]`` keys, the ``kind`` choices and the
"not used by kind", "missing (needed by kind)" and "give only one of" checks from these tables,
and :func:`efn_jax._app._scene.build` builds the objects through them, so the kind strings are
parsed here and nowhere else.

Adding an inlet is its class in :mod:`efn_jax._core._inlets`, one :class:`InletKind` in
:data:`INLETS` below (with its keys and its ``build``), a line of ``docs/scenes.md`` per new key,
and its test; a layout kind is the same with :class:`Kind` and :data:`LAYOUTS`.

Example:
    >>> INLETS.names
    ('step', 'smoothed_step', 'release', 'sine', 'bump', 'samples')
    >>> bump = INLETS.build({"kind": "bump", "amplitude": 2.0, "width": 0.5}, Units(), "[inlet]")
    >>> type(bump).__name__, float(bump.width)
    ('Bump', 0.5)
    >>> LAYOUTS["segments"].reads
    ('values', 'edges')
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._core._inlets import Bump, Inlet, Release, Samples, Sine, SmoothedStep, Step
from .._core._layouts import Chebyshev, ModeIsolating, Sampled, Segments, Uniform
from ._keys import Key, SceneError, number_key, positive_key, prefixed

__all__ = ["INLETS", "LAYOUTS", "InletKind", "Kind", "KindTable", "Units"]


@dataclasses.dataclass(frozen=True)
class Units:
    """The scales of a physical scene, for the SI keys (``pressure_pa``, ``delta_s``, …).

    Attributes:
        omega: the beam's frequency scale Ω in rad/s (``None`` for a ``[model]`` scene).
        E: Young's modulus in Pa (``None`` for a ``[model]`` scene).
        source: the scene's label, for the messages of the files a kind reads.
    """

    omega: float | None = None
    E: float | None = None
    source: str = "<scene>"

    @classmethod
    def of(cls, actuator, source: str = "<scene>") -> Units:
        """The units of ``actuator`` (``None``: a nondimensional scene)."""
        if actuator is None:
            return cls(source=source)
        return cls(float(actuator.omega), float(actuator.E), source)

    @property
    def physical(self) -> bool:
        return self.omega is not None


#: ``check(table, given, base, physical) -> [(key, message), ...]``: a kind's own checks of its
#: checked table (``given``: the keys the user wrote; ``base``: the scene's folder).
Check = Callable[[dict, set, Path, bool], list[tuple[str, str]]]


@dataclasses.dataclass(frozen=True)
class Kind:
    """One kind of a family: its keys, its checks and how it becomes an object.

    Attributes:
        name: the value of the ``kind`` key.
        build: ``build(table, units) -> object`` for a checked table (``table["kind"] ==
            name``); a ``ValueError``/``TypeError`` of the library is reported as ``[table]
            (name): message``.
        keys: the keys only this kind reads (besides the family's common keys), in the order
            of the documentation; a key that two kinds read is the same :class:`Key`.
        required: groups of keys; each group needs one of its keys (``missing`` names the
            first).
        exclusive: groups of keys of which at most one may be given.
        needs_actuator: keys in SI units (they need a physical ``[actuator]``).
        defaults: values filled in when neither the key nor one exclusive with it is given.
        check: the kind's own checks (see :data:`Check`), or ``None``.
    """

    name: str
    build: Callable[[dict, Units], Any]
    keys: Mapping[str, Key] = dataclasses.field(default_factory=dict)
    required: tuple[tuple[str, ...], ...] = ()
    exclusive: tuple[tuple[str, ...], ...] = ()
    needs_actuator: tuple[str, ...] = ()
    defaults: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    check: Check | None = None

    @property
    def reads(self) -> tuple[str, ...]:
        return tuple(self.keys)


def _no_content(inlet, nyquist: float) -> float:
    return min(nyquist, 1e3)


@dataclasses.dataclass(frozen=True)
class InletKind(Kind):
    """A kind of ``[inlet]``, with the time scales a scene reads from its inlet.

    Attributes:
        cls: the class ``build`` returns (what the scene knows of it without building one).
        content: ``content(inlet, nyquist)``: the highest frequency ν the inlet contains,
            capped by the grid's Nyquist frequency (for the regime and the automatic N).
        horizon: ``horizon(inlet)``: the default end ``T`` of the time grid.
        hold_step: ``hold_step(inlet, nu_content)``: the ``lti`` solver's largest step, or
            ``None`` (the solver's own).
    """

    cls: type[Inlet] = dataclasses.field(kw_only=True)
    content: Callable[[Any, float], float] = _no_content
    horizon: Callable[[Any], float] = lambda inlet: 40.0
    hold_step: Callable[[Any, float], float | None] = lambda inlet, nu_content: None

    @property
    def exponential(self) -> bool:
        """Whether the kind's inlet is a sum of exponentials (the ``closed`` method solves it)."""
        return self.cls.exponential_terms is not Inlet.exponential_terms


@dataclasses.dataclass(frozen=True)
class KindTable:
    """One family of kinds (the values of one table's ``kind`` key).

    Attributes:
        table: the scene table (``"inlet"``, ``"layout"``).
        doc: what the ``kind`` key chooses (for the documentation).
        default: the kind of a table without ``kind``.
        kinds: the entries, in the order of the documentation.
        common: keys every kind reads.
        exclusive, needs_actuator: as :class:`Kind`, for the common keys.
    """

    table: str
    doc: str
    default: str
    kinds: tuple[Kind, ...]
    common: Mapping[str, Key] = dataclasses.field(default_factory=dict)
    exclusive: tuple[tuple[str, ...], ...] = ()
    needs_actuator: tuple[str, ...] = ()

    def __post_init__(self):
        if len({k.name for k in self.kinds}) != len(self.kinds):
            raise ValueError(f"[{self.table}]: a kind is registered twice")
        seen: dict[str, Key] = dict(self.common)
        for kind in self.kinds:
            for name, key in kind.keys.items():
                if seen.setdefault(name, key) != key:
                    raise ValueError(f"[{self.table}] {name}: two kinds give it different specs")

    def __getitem__(self, name: str) -> Kind:
        for kind in self.kinds:
            if kind.name == name:
                return kind
        raise KeyError(name)

    def __iter__(self):
        return iter(self.kinds)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.kinds)

    def keys(self) -> dict[str, Key]:
        """The table's schema: ``kind``, the common keys, then each kind's keys in order."""
        out = {"kind": Key("choice", self.doc, self.default, choices=self.names)}
        out.update(self.common)
        for kind in self.kinds:
            for name, key in kind.keys.items():
                out.setdefault(name, key)
        return out

    def allowed(self, name: str) -> set[str]:
        """The keys a table of kind ``name`` may hold."""
        return {"kind", *self.common, *self[name].keys}

    def owners(self, key: str) -> list[str]:
        """The kinds that read ``key``."""
        return [k.name for k in self.kinds if key in k.keys]

    def exclusive_groups(self) -> list[tuple[str, ...]]:
        return [*self.exclusive, *(g for k in self.kinds for g in k.exclusive)]

    def actuator_keys(self) -> tuple[str, ...]:
        return (*self.needs_actuator, *(n for k in self.kinds for n in k.needs_actuator))

    def build(self, spec: dict, units: Units, where: str):
        """The object of a checked table; library errors become one-line scene errors.

        Raises:
            SceneError: ``source: where (kind): message``.
        """
        kind = spec["kind"]
        try:
            return self[kind].build(spec, units)
        except SceneError:
            raise  # already names the file and the key
        except (ValueError, TypeError) as e:
            raise prefixed(units.source, f"{where} ({kind})", e) from None


# --------------------------------------------------------------------------------------------
# [inlet]


def _amplitude(spec: dict, units: Units):
    """P̄ of the table: ``amplitude``, or ``pressure_pa / E``."""
    if "pressure_pa" in spec:
        return spec["pressure_pa"] / units.E
    return spec.get("amplitude")


def _time(spec: dict, key: str, units: Units, default: float = 0.1):
    """A duration in units of 1/Ω: ``key``, or ``key_s · Ω`` (default when neither)."""
    import jax.numpy as jnp

    if key in spec:
        return spec[key]
    if key + "_s" in spec:
        return spec[key + "_s"] * units.omega
    return jnp.asarray(default)


def read_samples(source, path, columns=2):
    """Two numeric columns of a CSV file; header and comment lines (#) are skipped."""
    rows = []
    try:
        text = Path(path).read_text("utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(
            f"{source}: [inlet] file: {path}: not a UTF-8 text file (byte "
            f"0x{err.object[err.start]:02x} at offset {err.start})"
        ) from None
    for lineno, row in enumerate(csv.reader(text.splitlines()), 1):
        if not row or row[0].lstrip().startswith("#"):
            continue
        try:
            values = [float(c) for c in row[:columns]]
        except ValueError:
            if rows:
                raise SceneError(
                    f"{source}: [inlet] file: {path}: line {lineno}: not a number"
                ) from None
            continue  # a header line
        if len(values) < columns:
            raise SceneError(
                f"{source}: [inlet] file: {path}: line {lineno}: expected {columns} columns"
            )
        rows.append(values)
    if len(rows) < 2:
        raise SceneError(f"{source}: [inlet] file: {path}: needs at least 2 samples")
    array = np.asarray(rows)
    return array[:, 0], array[:, 1]


def _samples(spec: dict, units: Units) -> Samples:
    if "file" in spec:
        times, values = read_samples(units.source, spec["file"])
    else:
        times, values = np.asarray(spec["times"]), np.asarray(spec["values"])
    if spec.get("time_unit") == "s":
        times = times * units.omega
    if spec.get("value_unit") == "Pa":
        values = values / units.E
    amplitude = _amplitude(spec, units)
    if amplitude is not None:
        values = values * amplitude
    return Samples(times, values)


def _check_samples(spec: dict, given: set, base: Path, physical: bool) -> list[tuple[str, str]]:
    """A samples file exists (its path made absolute), or inline times and values match."""
    problems = []
    if "file" in spec:
        file = Path(spec["file"]) if Path(spec["file"]).is_absolute() else base / spec["file"]
        if file.is_dir():
            problems.append(("file", f"{spec['file']!r} is a folder, not a CSV file"))
        elif not file.is_file():
            problems.append(("file", f"file not found: {spec['file']!r} (looked at {file})"))
        else:
            spec["file"] = str(file)
    elif "times" in spec or "values" in spec:
        if "times" not in spec or "values" not in spec:
            problems.append(("times", "give both times and values (or a file)"))
        elif len(spec["times"]) != len(spec["values"]):
            problems.append(
                ("values", f"has {len(spec['values'])} entries but times has {len(spec['times'])}")
            )
    elif not {"file", "times", "values"} & given:
        problems.append(("file", "missing (kind 'samples' needs a file, or times and values)"))
    if physical is False and (spec.get("time_unit") == "s" or spec.get("value_unit") == "Pa"):
        problems.append(("time_unit", "SI units need a physical [actuator]"))
    return problems


def _sine_frequency(spec: dict, units: Units):
    if "frequency" in spec:
        return spec["frequency"]
    return 2 * math.pi * spec["frequency_hz"] / units.omega


#: Without ``amplitude`` or ``pressure_pa`` an inlet is per unit P̄.
_UNIT = {"amplitude": 1.0}

INLETS = KindTable(
    table="inlet",
    doc="the waveform P_in(T)",
    default="step",
    common={
        "amplitude": number_key("P̄ = p/E (nondimensional)"),
        "pressure_pa": number_key("P̄ as a gauge pressure in Pa (needs [actuator])"),
    },
    exclusive=(("amplitude", "pressure_pa"),),
    needs_actuator=("pressure_pa",),
    kinds=(
        InletKind("step", lambda s, u: Step(_amplitude(s, u)), cls=Step, defaults=_UNIT),
        InletKind(
            "smoothed_step",
            lambda s, u: SmoothedStep(_amplitude(s, u), _time(s, "delta", u)),
            keys={
                "delta": number_key(
                    "smoothed_step: rise time δ (units of 1/Ω)", low=1e-9, high=1e9
                ),
                "delta_s": positive_key("smoothed_step: rise time in s (needs [actuator])"),
            },
            exclusive=(("delta", "delta_s"),),
            needs_actuator=("delta_s",),
            cls=SmoothedStep,
            defaults=_UNIT,
            content=lambda inlet, nyquist: min(5.0 / float(inlet.delta), nyquist),
            hold_step=lambda inlet, nu_content: 0.05 / max(nu_content, 1e-9),
        ),
        InletKind("release", lambda s, u: Release(_amplitude(s, u)), cls=Release, defaults=_UNIT),
        InletKind(
            "sine",
            lambda s, u: Sine(_amplitude(s, u), _sine_frequency(s, u), s.get("phase", 0.0)),
            keys={
                "frequency": number_key("sine: ν = ω/Ω", low=0.0),
                "frequency_hz": number_key("sine: frequency in Hz (needs [actuator])", low=0.0),
                "phase": number_key("sine: phase θ in radians", 0.0),
            },
            required=(("frequency", "frequency_hz"),),
            exclusive=(("frequency", "frequency_hz"),),
            needs_actuator=("frequency_hz",),
            cls=Sine,
            defaults=_UNIT,
            content=lambda inlet, nyquist: float(inlet.frequency),
            horizon=lambda inlet: max(40.0, 10 * 2 * math.pi / max(float(inlet.frequency), 1e-3)),
            hold_step=lambda inlet, nu_content: 0.05 / max(nu_content, 1e-9),
        ),
        InletKind(
            "bump",
            lambda s, u: Bump(_amplitude(s, u), _time(s, "width", u)),
            keys={
                # Below 1e-9 the bump is a delta function no pressure-mode count resolves.
                "width": number_key("bump: duration w (units of 1/Ω)", low=1e-9, high=1e9),
                "width_s": positive_key("bump: duration in s (needs [actuator])"),
            },
            exclusive=(("width", "width_s"),),
            needs_actuator=("width_s",),
            cls=Bump,
            defaults=_UNIT,
            content=lambda inlet, nyquist: min(6 * math.pi / float(inlet.width), nyquist),
            hold_step=lambda inlet, nu_content: float(inlet.width) / 40.0,
        ),
        InletKind(
            "samples",
            _samples,
            keys={
                "file": Key("path", "samples: CSV file (relative to the scene file)"),
                "times": Key("numbers", "samples: sample times (inline, instead of file)", low=0.0),
                "values": Key("numbers", "samples: sample values (inline, instead of file)"),
                "time_unit": Key(
                    "choice", "samples: unit of the time column", "T", choices=("T", "s")
                ),
                "value_unit": Key(
                    "choice", "samples: unit of the value column", "P", choices=("P", "Pa")
                ),
            },
            exclusive=(("file", "times"),),
            cls=Samples,
            check=_check_samples,
            horizon=lambda inlet: float(np.asarray(inlet.times)[-1]),
        ),
    ),
)


# --------------------------------------------------------------------------------------------
# [layout]


def _uniform(spec: dict, units: Units):
    if "value" in spec:
        return Uniform(spec["value"])
    # A physical scene without a value: the actuator's own channel density (Model's default).
    return None if units.physical else Uniform()  # Φ̄ = 1


#: Φ on the segments or at the sample points.
_PHI_VALUES = Key("numbers", "segments / sampled: Φ on each segment / at each X")

LAYOUTS = KindTable(
    table="layout",
    doc="the family of Φ(X)",
    default="uniform",
    kinds=(
        Kind(
            "uniform",
            _uniform,
            keys={"value": number_key("uniform: Φ̄ (default: the actuator's Φ̄, or 1)")},
        ),
        Kind(
            "segments",
            lambda s, u: Segments(s["values"], s.get("edges")),
            keys={
                "values": _PHI_VALUES,
                "edges": Key("numbers", "segments: S + 1 edges from 0 to 1 (default: equal)"),
            },
            required=(("values",),),
        ),
        Kind(
            "mode_isolating",
            lambda s, u: ModeIsolating(s["mode"], s.get("scale")),
            keys={
                "mode": Key("integer", "mode_isolating: k in Φ = s Ψ_k''", low=1, high=2000),
                "scale": number_key("mode_isolating: s (default 1/α_k², max |Φ| = 2)"),
            },
            required=(("mode",),),
        ),
        Kind(
            "chebyshev",
            lambda s, u: Chebyshev(s["coefficients"]),
            keys={"coefficients": Key("numbers", "chebyshev: c_j in Σ c_j T_j(2X − 1)")},
            required=(("coefficients",),),
        ),
        Kind(
            "sampled",
            lambda s, u: Sampled(s["X"], s["values"]),
            keys={
                "X": Key("numbers", "sampled: positions in [0, 1]", low=0.0, high=1.0),
                "values": _PHI_VALUES,
            },
            required=(("X",), ("values",)),
        ),
    ),
)

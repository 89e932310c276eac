"""The checks of a design scene that involve several keys or tables (after the schema's).

Each problem is one line naming the file, the table and key, the value and what is allowed;
:func:`check_study` raises them together as one :class:`~efn_jax._app._schema.SceneError`.
:func:`check_dxf` refuses a ``[fabrication]`` that asks for DXF without ``ezdxf``, before a
model is built or a design spent.
"""

from __future__ import annotations

import numpy as np

from ._schema import SceneError

__all__ = ["check_dxf", "check_study"]


def _near(value, values) -> bool:
    return any(abs(value - g) <= 1e-12 * max(1.0, abs(g)) for g in values)


def _check_front(front, fab, spec, err) -> None:
    objective, param = spec["objective"], spec["parametrisation"]
    if "floors" not in front:
        err("[front] floors", "missing (the stroke floors of the front, e.g. [1.0, 0.3])")
    if objective != "isolate":
        err(
            "[front]",
            f"a front isolates a mode: needs [design] objective = 'isolate', not {objective!r}",
        )
    if param != "bounded_chebyshev":
        err(
            "[front]", "needs [design] parametrisation = 'bounded_chebyshev' (Φ bounded by phi_max)"
        )
    if spec.get("stroke_floor") is not None:
        err("[design] stroke_floor", "give the floors in [front] floors, not stroke_floor")
    floors = front.get("floors", [])
    for f in front.get("report_at") or []:
        if not _near(f, floors):
            err("[front] report_at", f"{f!r} is not one of the floors {floors}")
    if fab is not None:
        for f in fab.get("floors") or []:
            if not _near(f, floors):
                err("[fabrication] floors", f"{f!r} is not one of [front] floors {floors}")


def _check_networks(nets, front, fab, spec, err) -> None:
    objective, param = spec["objective"], spec["parametrisation"]
    if front is not None:
        err("[[network]]", "a scene traces a front or designs networks, not both")
    if fab is not None and fab.get("refine_steps", 0):
        err(
            "[fabrication] refine_steps",
            f"{fab['refine_steps']!r}: not with [[network]] (the networks' inviscid "
            "objectives integrate on a static rule that cannot follow moving chambers; "
            "give 0)",
        )
    if fab is not None and fab.get("n_chambers", "auto") != "auto":
        err(
            "[fabrication] n_chambers",
            f"{fab['n_chambers']!r}: with [[network]] only 'auto' (each network's own budget, "
            "scaled jointly to the shared density bound Φ_max and the chambers that fit)",
        )
    if objective != "isolate":
        err(
            "[[network]]",
            f"each network isolates its mode: needs [design] objective = "
            f"'isolate', not {objective!r}",
        )
    if param == "fixed":
        err(
            "[[network]]",
            "give each network its layout (a [[network]] layout table) "
            "instead of [design] parametrisation = 'fixed'",
        )
    if len(nets) < 1:
        err("[[network]]", "needs at least one network")


def _check_targets(spec, err) -> None:
    """``match_magnitude``'s target curve, and the keys only one objective takes."""
    objective = spec["objective"]
    if objective == "match_magnitude":
        if spec.get("band") is None:
            err("[design] band", "missing (match_magnitude fits |H| over band = [ν_lo, ν_hi])")
        nu, db = spec.get("target_nu"), spec.get("target_db")
        if nu is None or db is None:
            err("[design] target_db", "missing (match_magnitude needs target_nu and target_db)")
        elif len(nu) != len(db):
            err("[design] target_db", f"has {len(db)} values but target_nu has {len(nu)}")
        elif np.any(np.diff(nu) <= 0):
            err("[design] target_nu", f"must be increasing, got {nu}")
        elif spec.get("band") is not None and not (
            nu[0] <= spec["band"][0] < spec["band"][1] <= nu[-1]
        ):
            err(
                "[design] target_nu",
                f"[{nu[0]!r}, {nu[-1]!r}] must cover band {list(spec['band'])}",
            )
    elif spec.get("target_db") is not None or spec.get("target_nu") is not None:
        err("[design] target_db", "only with objective = 'match_magnitude'")
    if objective != "peak_at" and spec.get("nu_star") is not None:
        err("[design] nu_star", "only with objective = 'peak_at'")


def check_study(tables: dict, spec: dict, source: str) -> None:
    """Checks that involve several keys or tables; one line per problem.

    Raises:
        SceneError: the problems found.
    """
    problems: list[str] = []

    def err(where, message):
        problems.append(f"{source}: {where}: {message}")

    front, fab, nets = tables.get("front"), tables.get("fabrication"), tables.get("network")
    param = spec["parametrisation"]
    physical = "model" not in tables
    if front is not None:
        _check_front(front, fab, spec, err)
    elif fab is not None and fab.get("floors") is not None:
        err("[fabrication] floors", "only with [front] (which of its designs to build)")
    if nets is not None:
        _check_networks(nets, front, fab, spec, err)
    if fab is not None and not physical:
        err("[fabrication]", "needs a physical [actuator] (chamber sizes in mm), not [model]")
    _check_targets(spec, err)
    if spec.get("phi_max") is not None and param != "bounded_chebyshev":
        err("[design] phi_max", "only with parametrisation = 'bounded_chebyshev'")
    if param == "fixed" and spec.get("stroke_floor") is not None:
        err("[design] stroke_floor", "a fixed layout is not optimised (no floor to keep)")
    if problems:
        raise SceneError(problems)


def check_dxf(fabrication, source: str) -> None:
    """A ``[fabrication]`` that writes DXF needs ``ezdxf``: a scene error if it is missing.

    Raises:
        SceneError: one line naming the key, the value and the two ways out.
    """
    from .._io._chamber_files import require_ezdxf

    if fabrication is None or "dxf" not in fabrication.get("write", ("csv", "svg", "dxf")):
        return
    try:
        require_ezdxf()
    except ImportError:
        raise SceneError(
            f"{source}: [fabrication] write: 'dxf' needs the 'ezdxf' package, which is not "
            "installed: pip install 'efn_jax[cad]' (or pip install ezdxf), or leave 'dxf' out "
            "of write (e.g. write = ['csv', 'svg'])"
        ) from None

"""The lines ``efn-jax design`` prints for a study's summary (its headline numbers)."""

from __future__ import annotations

__all__ = ["headline"]


def _g(value) -> str:
    return "—" if value is None else f"{value:.3g}"


def headline(summary: dict) -> list[str]:
    """The lines ``efn-jax design`` prints for a study's summary."""
    kind = summary.get("kind", "design")
    lines = []
    if kind == "front":
        for label, row in summary["key_numbers"]["leakage_at_stroke"].items():
            parts = ", ".join(
                f"{k} stroke {_g(v)}" for k, v in row.items() if k.replace(".", "").isdigit()
            )
            lines.append(
                f"  {label}: leakage at {parts}; Ψ'' at the bound {_g(row['psi_at_density_bound'])}"
                f" (stroke ≤ {_g(row['psi_max_stroke'])}), uniform {_g(row['uniform'])}"
            )
    elif kind == "networks":
        lines.append(
            "  cross-leakage per inlet: " + ", ".join(_g(v) for v in summary["cross_leakage"])
        )
    elif kind == "fixed":
        values = ", ".join(
            f"{k} {v:.3g}" for k, v in summary["final"].items() if isinstance(v, int | float)
        )
        lines.append(f"  layout as given: {values}")
    for point in summary.get("verification", {}).get("points", []):
        lines.append(
            f"  |H(ν = {point['nu']:.4g})| from an lti sine response: {point['time']:.6g} "
            f"(FRF {point['frf']:.6g}, relative difference {point['relative_difference']:.1e})"
        )
    fab_rows = summary.get("key_numbers", {}).get("fabrication", {})
    if kind == "networks" and fab_rows:
        lines.append(
            f"  built networks: {fab_rows['n_chambers']} chambers, cross-leakage "
            + ", ".join(
                f"{_g(a)} → {_g(b)}"
                for a, b in zip(
                    fab_rows["cross_leakage_continuous"], fab_rows["cross_leakage_buildable"]
                )
            )
            + ", stroke "
            + ", ".join(
                f"{_g(a)} → {_g(b)}"
                for a, b in zip(fab_rows["stroke_continuous"], fab_rows["stroke_buildable"])
            )
        )
        fab_rows = {}
    for label, row in fab_rows.items():
        if "leakage_buildable" in row:
            lines.append(
                f"  built {label}: {row['n_chambers']} chambers, leakage "
                f"{_g(row['leakage_continuous'])} → {_g(row['leakage_buildable'])}, stroke "
                f"{_g(row['stroke_continuous'])} → {_g(row['stroke_buildable'])}"
            )
        else:
            text = (
                f"  built {label}: {row['n_chambers']} chambers, objective "
                f"{_g(row['objective_continuous'])} → {_g(row['objective_buildable'])}"
            )
            if "worst_ratio_buildable" in row:
                text += (
                    f", worst other resonance {_g(row['worst_ratio_continuous'])} → "
                    f"{_g(row['worst_ratio_buildable'])} of |H(ν*)|"
                )
            lines.append(text)
        if "warning" in row:
            lines.append(f"  WARNING: {row['warning']}")
    return lines

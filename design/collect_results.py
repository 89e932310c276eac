"""Copy the final designs of finished study runs into design/results/<stem>.json.

    PYTHONPATH=$PWD python design/collect_results.py RUNS_DIR [STEM ...]

RUNS_DIR/<stem>/ is the ``--out`` folder of ``efn-jax design design/<stem>.toml``. What is
kept is what the pinned-number test (tests/test_studies.py::test_study_pins) re-evaluates:
the final layout (``layout.json``; a front's reported designs from ``front_layouts.json``; each
network's coefficients and side), the chamber tables as written, and, for the record, the
summary's ``key_numbers``. Nothing here computes physics.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from efn_jax import write_atomic


def collect(run: Path) -> dict:
    summary = json.loads((run / "summary.json").read_text())
    out: dict = {"kind": summary.get("kind", "design"), "key_numbers": summary.get("key_numbers")}
    if (run / "layout.json").is_file():
        out["layout"] = json.loads((run / "layout.json").read_text())
    if summary.get("kind") == "front":
        layouts = json.loads((run / "front_layouts.json").read_text())
        out["front_layouts"] = {
            label: [p for p in points if p["floor"] in summary["report_at"]]
            for label, points in layouts.items()
        }
    if summary.get("kind") == "networks":
        out["networks"] = [
            {"mode": n["mode"], "side": n["side"], "layout": n["layout"]}
            for n in summary["networks"]
        ]
    out["chambers"] = {p.name: p.read_text() for p in sorted(run.glob("chambers*.csv"))}
    return out


def main(argv: list[str]) -> None:
    runs = Path(argv[0])
    stems = argv[1:] or sorted(p.name for p in runs.iterdir() if (p / "summary.json").is_file())
    for stem in stems:
        target = Path(__file__).parent / "results" / f"{stem}.json"
        write_atomic(target, json.dumps(collect(runs / stem), indent=1) + "\n")
        print(target)


if __name__ == "__main__":
    main(sys.argv[1:])

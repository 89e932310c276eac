"""Run the efn_jax benchmarks and regenerate benchmarks/RESULTS.md (issue 6).

    python benchmarks/run.py            # the recorded run (estimated 15–25 min on a quiet 2-core CPU)
    python benchmarks/run.py --quick    # smaller sizes, for validating the scripts
    python benchmarks/run.py --tiny --out /tmp/b --results /tmp/b/RESULTS.md --json /tmp/b/r.json

Writes ``results.json``, ``accuracy.csv`` and plots to ``--out`` (default ``benchmarks/out/``,
gitignored), the small committed summary ``benchmarks/results.json`` (read by
``notebooks/03_speed_accuracy.ipynb``) and ``benchmarks/RESULTS.md``. Sections: ``accuracy``
(bench_accuracy), ``baselines`` (bench_baselines), ``throughput`` (bench_throughput) and
``design`` (bench_design, if present and it has ``run(mode, log)``).
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _common import MODES, environment, fmt  # noqa: E402

SECTIONS = ("accuracy", "baselines", "throughput", "design")
MODULES = {
    "accuracy": "bench_accuracy",
    "baselines": "bench_baselines",
    "throughput": "bench_throughput",
    "design": "bench_design",
}

TARGETS = {
    "step": "closed tip step response (2000 times, N=10, M=200) ≥ 10× faster than solve_ivp",
    "frf_state_space": "general-layout FRF (1000 freq., N=20, M=200) ≥ 100× faster than state-space baselines",
    "frf_bound": "general-layout FRF within 5× of its flop-count bound",
    "ode_regime": "ode cost at τ=1e-4 within 10× of its cost at τ=1",
    "gradient": "gradient/forward ≤ 5",
}


def _clean(value):
    """JSON-safe copy (NaN/inf → None, numpy scalars → Python)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def targets(results):
    """Measured ratio, threshold and verdict for each issue-6 target (those measured)."""
    out = {}
    base = results.get("baselines")
    if base and "step" in base:
        values = [
            s["speedup_vs_fastest_solve_ivp"]
            for s in base["step"]
            if s.get("speedup_vs_fastest_solve_ivp")
        ]
        if values:
            worst = min(values)
            detail = "; ".join(
                f"τ={s['tau']:g}: ×{s['speedup_vs_fastest_solve_ivp']:.3g}"
                for s in base["step"]
                if s.get("speedup_vs_fastest_solve_ivp")
            )
            out["step"] = {
                "measured": worst,
                "threshold": 10.0,
                "pass": worst >= 10.0,
                "detail": detail,
            }
    if base and "frf" in base:
        frf = base["frf"]
        if frf.get("speedup_vs_fastest_state_space"):
            value = frf["speedup_vs_fastest_state_space"]
            out["frf_state_space"] = {
                "measured": value,
                "threshold": 100.0,
                "pass": value >= 100.0,
                "detail": f"vs fastest state-space baseline (slowest: ×{frf['speedup_vs_slowest_state_space']:.3g})",
            }
        value = frf["kernel_over_bound"]
        out["frf_bound"] = {
            "measured": value,
            "threshold": 5.0,
            "pass": value <= 5.0,
            "detail": (
                f"kernel {frf['rows']['closed FRF kernel (jit)']['time_s'] * 1e3:.3g} ms vs bound "
                f"{frf['bound_s_f64'] * 1e3:.3g} ms ({frf['flops_total'] / 1e6:.3g} Mflop at "
                f"{frf['peak_flops_f64'] / 1e9:.3g} GF/s); incl. coupling ×{frf['full_over_bound']:.3g}"
            ),
        }
    acc = results.get("accuracy")
    if acc and acc.get("ode_regime_ratio"):
        ratios = acc["ode_regime_ratio"]
        worst = max(ratios.values())
        out["ode_regime"] = {
            "measured": worst,
            "threshold": 10.0,
            "pass": worst <= 10.0,
            "detail": "; ".join(f"{k}: ×{v:.3g}" for k, v in ratios.items()),
        }
    thr = results.get("throughput")
    if thr and "gradient" in thr:
        value = thr["gradient"]["ratio_value_and_grad"]
        out["gradient"] = {
            "measured": value,
            "threshold": 5.0,
            "pass": value <= 5.0,
            "detail": f"value_and_grad/forward; grad alone ×{thr['gradient']['ratio_grad']:.3g}",
        }
    return out


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += [
        "| " + " | ".join(fmt(c) if not isinstance(c, str) else c for c in row) + " |"
        for row in rows
    ]
    return lines


def markdown(results):
    env = results["environment"]
    lines = [
        "# Benchmark results",
        "",
        "Generated by `python benchmarks/run.py"
        + ("" if env["mode"] == "full" else f" --{env['mode']}")
        + "`; do not edit by hand. Ratios, not bare seconds, are the result: every ratio "
        "compares two runs in the same process on the same scene.",
        "",
        f"- mode: **{env['mode']}**"
        + ("" if env["mode"] == "full" else " (reduced sizes; validation only)"),
        f"- date: {env['date']}; wall time of the run: {results['wall_s']:.0f} s",
        f"- device: {env['device']}; CPU count: {env['cpu_count']}; 1-min load at start: "
        f"{fmt(env['load_avg_1min_at_start'])}",
        f"- jax {env['jax']}, numpy {env['numpy']}, scipy {env['scipy']}, python-control "
        f"{env['control'] or 'not installed'}, Python {env['python']}",
        f"- dtype: {env['dtype']}",
        "- timing: first call reported as compile time; cost = median of repeats after "
        "`jax.block_until_ready` (sub-2 ms calls looped)",
        "",
    ]
    if results.get("targets"):
        lines += ["## Targets", ""]
        rows = [
            [
                TARGETS[k],
                fmt(v["measured"]),
                fmt(v["threshold"]),
                "**pass**" if v["pass"] else "**FAIL**",
                v["detail"],
            ]
            for k, v in results["targets"].items()
        ]
        lines += _table(["target", "measured", "threshold", "verdict", "detail"], rows) + [""]
    acc = results.get("accuracy")
    if acc:
        scene = acc["scene"]
        lines += [
            "## Error against time, per method and regime",
            "",
            f"Scene: {scene['inlet']} inlet, {scene['layout']}, ζ = {scene['zeta']}, tip on "
            f"{scene['n_T']} times in [0, {scene['T_end']:g}]. Error: max |ΔD_tip| against "
            f"{scene['reference']} (steady tip 0.5). Cost ratio: against {scene['baseline']} in "
            "the same process. Plot: `benchmarks/out/error_vs_time.png`.",
            "",
        ]
        for tau in sorted({r["tau"] for r in acc["rows"]}):
            lines += [f"### τ = {tau:g}", ""]
            rows = []
            for r in acc["rows"]:
                if r["tau"] != tau:
                    continue
                label = r["label"] + (
                    " (float32)" if r["dtype"] == "float32" and "float32" not in r["label"] else ""
                )
                if "error" not in r:
                    rows.append([label, "skipped", "–", "–", "–", r["skipped"][:80]])
                    continue
                rows.append(
                    [
                        label,
                        fmt(r["error"]),
                        fmt(r["time_s"] * 1e3),
                        fmt(r["ratio_to_closed"]),
                        fmt(r["compile_s"]),
                        str(r["repeats"]),
                    ]
                )
            lines += _table(
                ["method", "max error", "time (ms)", "× closed", "compile (s)", "repeats"], rows
            ) + [""]
    base = results.get("baselines")
    if base:
        lines += ["## Baselines (same process, same scene)", ""]
        for s in base["step"]:
            lines += [
                f"### Tip step response: τ = {s['tau']:g}, N = {s['N']}, M = {s['M']}, {s['n_T']} times in [0, {s['T_end']:g}]",
                "",
                "solve_ivp at rtol = 1e-8, atol = 1e-10 (its error is against the closed form of the same truncated system).",
                "",
            ]
            rows = []
            for name, r in s["rows"].items():
                if "time_s" not in r:
                    rows.append([name, "skipped", "–", "–", r.get("skipped", "")])
                    continue
                rows.append(
                    [
                        name,
                        fmt(r["time_s"] * 1e3),
                        fmt(r["ratio_to_closed"]),
                        fmt(r.get("error")),
                        f"compile {fmt(r['compile_s'])} s"
                        if "compile_s" in r
                        else f"nfev {r.get('nfev', '–')}",
                    ]
                )
            lines += _table(
                ["implementation", "time (ms)", "× closed (jit)", "max error", "note"], rows
            ) + [""]
        frf = base["frf"]
        lines += [
            f"### FRF of a general layout: {frf['layout']}, τ = {frf['tau']:g}, {frf['F']} frequencies, N = {frf['N']}, M = {frf['M']}, tip",
            "",
            f"Errors are max |ΔH_tip| against the closed form (max |H_tip| = {fmt(frf['max_abs_tip'])}).",
            "",
        ]
        rows = []
        for name, r in frf["rows"].items():
            if "time_s" not in r:
                rows.append([name, "skipped", "–", "–", r.get("skipped", "")])
                continue
            rows.append(
                [
                    name,
                    fmt(r["time_s"] * 1e3),
                    fmt(r["ratio_to_closed"]),
                    fmt(r.get("error")),
                    f"compile {fmt(r['compile_s'])} s" if "compile_s" in r else "",
                ]
            )
        lines += _table(
            ["implementation", "time (ms)", "× closed FRF", "max error", "note"], rows
        ) + [""]
        lines += [
            "Flop count of the closed-form FRF kernel (F frequencies, N beam modes, M pressure "
            "modes, P = 1 output point; complex MAC = 8 real flops since `b @ j.T` promotes the "
            "real j to complex — the minimum with real j is 4):",
            "",
        ]
        lines += _table(["term", "flops"], [[k, fmt(float(v))] for k, v in frf["flops"].items()])
        lines += [
            "",
            f"Total {frf['flops_total'] / 1e6:.3g} Mflop; measured {frf['peak_matmul_n']}² matmul peak "
            f"{frf['peak_flops_f64'] / 1e9:.3g} GF/s (float64), {frf['peak_flops_f32'] / 1e9:.3g} GF/s "
            f"(float32); bound {frf['bound_s_f64'] * 1e3:.3g} ms. Kernel / bound: ×{frf['kernel_over_bound']:.3g} "
            f"(float32 ×{frf['kernel_over_bound_f32']:.3g}); whole `ej.frf` incl. the model's coupling "
            f"quadrature / bound: ×{frf['full_over_bound']:.3g}. Throughput {frf['throughput_freq_modes_per_s']:.3g} "
            f"frequency·modes/s (kernel {frf['throughput_kernel_freq_modes_per_s']:.3g}).",
            "",
        ]
    thr = results.get("throughput")
    if thr:
        b = thr["batched"]
        lines += [
            "## Throughput",
            "",
            f"### Batched designs (`eqx.filter_jit(eqx.filter_vmap(...))` over Chebyshev coefficients; tip FRF, {b['F']} frequencies, N = {b['N']}, M = {b['M']})",
            "",
        ]
        lines += _table(
            ["batch B", "time (ms)", "designs/s", "compile (s)"],
            [
                [str(r["B"]), fmt(r["time_s"] * 1e3), fmt(r["designs_per_s"]), fmt(r["compile_s"])]
                for r in b["rows"]
            ],
        )
        lp = b["loop"]
        lines += [
            "",
            f"Cost exponent in B: {b['exponent_B']:.2f}. vmap of B = {lp['B']} vs a Python loop of the single jitted design: ×{lp['speedup']:.3g} faster.",
            "",
        ]
        g = thr["gradient"]
        lines += [
            "### Gradient / forward",
            "",
            f"Objective: {g['objective']}, N = {g['N']}, M = {g['M']}, {g['n_params']} Chebyshev coefficients. "
            f"Forward {g['forward']['time_s'] * 1e3:.3g} ms; value_and_grad {g['value_and_grad']['time_s'] * 1e3:.3g} ms "
            f"(×{g['ratio_value_and_grad']:.3g}); grad {g['grad']['time_s'] * 1e3:.3g} ms (×{g['ratio_grad']:.3g}); gradient finite: {fmt(g['finite'])}.",
            "",
            "### Scaling exponents (slope of log cost against log size)",
            "",
        ]
        lines += _table(
            ["cost of", "sizes", "exponent", "times (ms)"],
            [
                [
                    name,
                    ", ".join(str(x) for x in s["sizes"]),
                    f"{s['exponent']:.2f}",
                    ", ".join(fmt(t * 1e3) for t in s["time_s"]),
                ]
                for name, s in thr["scaling"].items()
            ]
            + [
                [
                    "batched FRF: B",
                    ", ".join(str(r["B"]) for r in b["rows"]),
                    f"{b['exponent_B']:.2f}",
                    ", ".join(fmt(r["time_s"] * 1e3) for r in b["rows"]),
                ]
            ],
        )
        lines += [""]
    if results.get("design"):
        lines += [
            "## Design benchmark (bench_design)",
            "",
            "See `benchmarks/out/results.json` (`design`).",
            "",
        ]
    if results.get("errors"):
        lines += (
            ["## Sections that failed", ""]
            + [f"- {k}: `{v.splitlines()[-1]}`" for k, v in results["errors"].items()]
            + [""]
        )
    return "\n".join(lines)


def summary(results):
    """The small committed JSON the notebook reads (no per-repeat detail)."""
    keep = {k: results[k] for k in ("environment", "wall_s", "targets") if k in results}
    if "accuracy" in results:
        keep["accuracy"] = {
            "scene": results["accuracy"]["scene"],
            "rows": [
                {
                    k: r.get(k)
                    for k in (
                        "tau",
                        "method",
                        "label",
                        "N",
                        "M",
                        "dtype",
                        "error",
                        "time_s",
                        "compile_s",
                        "ratio_to_closed",
                        "skipped",
                    )
                    if k in r
                }
                for r in results["accuracy"]["rows"]
            ],
            "ode_regime_ratio": results["accuracy"]["ode_regime_ratio"],
        }
    if "baselines" in results:
        keep["baselines"] = results["baselines"]
    if "throughput" in results:
        keep["throughput"] = results["throughput"]
    return keep


def plot(results, out):
    acc = results.get("accuracy")
    if not acc:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    taus = sorted({r["tau"] for r in acc["rows"]})
    fig, axes = plt.subplots(1, len(taus), figsize=(4.2 * len(taus), 3.8), squeeze=False)
    markers = {"closed": "o", "lti": "s", "ode": "^", "pde": "D", "fd": "v"}
    for ax, tau in zip(axes[0], taus):
        for method, marker in markers.items():
            pts = [
                (r["time_s"], max(r["error"], 1e-17))
                for r in acc["rows"]
                if r["tau"] == tau
                and r["method"] == method
                and "error" in r
                and r["dtype"] == "float64"
            ]
            if pts:
                x, y = zip(*sorted(pts))
                ax.loglog(x, y, marker=marker, label=method)
        ax.set_title(f"τ = {tau:g}")
        ax.set_xlabel("wall time (s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("max |ΔD_tip|")
    axes[0][0].legend()
    fig.tight_layout()
    path = Path(out) / "error_vs_time.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="reduced sizes (validation)")
    size.add_argument("--tiny", action="store_true", help="minimal sizes (the smoke test)")
    parser.add_argument(
        "--out", default=str(HERE / "out"), help="output folder (default benchmarks/out)"
    )
    parser.add_argument("--results", default=str(HERE / "RESULTS.md"), help="markdown summary path")
    parser.add_argument(
        "--json", default=str(HERE / "results.json"), help="committed JSON summary path"
    )
    parser.add_argument(
        "--only", nargs="+", choices=SECTIONS, default=list(SECTIONS), help="sections to run"
    )
    args = parser.parse_args(argv)
    mode = "tiny" if args.tiny else "quick" if args.quick else "full"
    assert mode in MODES
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results = {"environment": environment(mode), "errors": {}}
    for section in args.only:
        try:
            module = importlib.import_module(MODULES[section])
        except ImportError:
            if section == "design":
                continue
            raise
        if not hasattr(module, "run"):
            continue
        print(f"[{section}]", flush=True)
        t0 = time.perf_counter()
        try:
            results[section] = module.run(mode, log=lambda s: print(s, flush=True))
        except Exception:
            if section != "design":
                raise
            results["errors"][section] = traceback.format_exc()
        print(f"[{section}] {time.perf_counter() - t0:.1f} s", flush=True)
    results["wall_s"] = time.perf_counter() - start
    results["targets"] = targets(results)
    results = _clean(results)
    (out / "results.json").write_text(json.dumps(results, indent=1, ensure_ascii=False))
    if "accuracy" in results:
        with open(out / "accuracy.csv", "w", newline="") as handle:
            fields = [
                "tau",
                "method",
                "label",
                "N",
                "M",
                "dtype",
                "error",
                "time_s",
                "compile_s",
                "ratio_to_closed",
                "repeats",
                "skipped",
            ]
            writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(results["accuracy"]["rows"])
    plot(results, out)
    Path(args.json).write_text(
        json.dumps(_clean(summary(results)), indent=1, ensure_ascii=False) + "\n"
    )
    Path(args.results).write_text(markdown(results) + "\n")
    print(f"wrote {args.results}, {args.json} and {out}/ in {results['wall_s']:.0f} s")
    for key, value in results["targets"].items():
        print(
            f"  {'PASS' if value['pass'] else 'FAIL'} {TARGETS[key]}: {value['measured']:.3g} ({value['detail']})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The ``efn-jax`` command: run scenes, reproduce the paper's figures, inspect a scene.

    efn-jax run [SCENE] [--set KEY=VALUE ...] [--out DIR] [--force]
    efn-jax reproduce [--out DIR] [--force]
    efn-jax info [SCENE] [--set KEY=VALUE ...] [--json]
    efn-jax design SCENE [--set KEY=VALUE ...] [--out DIR] [--resume]
    efn-jax fit SCENE --data FILE.csv [--set KEY=VALUE ...] [--out DIR] [--force]

Exit codes: 0 success; 2 bad input (one line per problem on stderr, no traceback); 1 internal
error (a short message; the traceback with ``--debug``). See ``docs/scenes.md``.

Compiled functions are kept in a persistent JAX compilation cache, ``$XDG_CACHE_HOME/efn_jax/jax``
(default ``~/.cache/efn_jax/jax``), so that a second run of a scene skips XLA compilation; set
``EFN_JAX_NO_CACHE=1`` to switch it off. A ``JAX_COMPILATION_CACHE_DIR`` set in the environment
is used as it is.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

__all__ = ["main"]


class InputError(Exception):
    """Bad input that is not a scene problem (e.g. a result that is not finite): exit 2."""


# --------------------------------------------------------------------------------------------
# run


def _out_path(args, default: Path) -> Path:
    return Path(args.out) if args.out else default


def _cmd_run(args) -> int:
    from ._app._runs import run_scene

    summary = run_scene(args.scene, args.out, args.set, force=args.force)
    model = summary["model"]
    print(
        f"efn-jax run: {summary['scene']} ({model['method']}, N={model['n_modes']}, "
        f"M={model['n_pressure_modes']}, {summary['regime']}) → {summary['out']} "
        f"[{len(summary['files'])} files, {summary['wall_s']['total']:.1f} s]"
    )
    if summary.get("linearity_warning"):
        print(f"efn-jax run: warning: {summary['linearity_warning']}", file=sys.stderr)
    return 0


# --------------------------------------------------------------------------------------------
# info


def _cmd_info(args) -> int:
    from ._app._runs import model_summary
    from ._app._scene import load_scene
    from ._io._files import json_text

    plan = load_scene(args.scene, args.set)
    derived = plan.derived()
    info = {
        "scene": plan.name,
        "source": plan.source,
        "derived": derived,
        "model": {
            **model_summary(plan),
            "layout": type(plan.model.layout).__name__,
            "inlet": type(plan.inlet).__name__,
        },
    }
    if args.json:
        print(json_text(info), end="")
        return 0
    lines = [f"scene: {plan.name} ({plan.source})"]
    if plan.actuator is not None:
        lines += [
            f"  Ω = {derived['omega_rad_per_s']:.6g} rad/s "
            f"(f₁ = {derived['f1_hz']:.4g} Hz, f₂ = {derived['f2_hz']:.4g} Hz, "
            f"{plan.model.beam} beam)",
            f"  fluid μ = {derived['viscosity_pa_s']:.3g} Pa·s; τ = {derived['tau']:.4g} "
            f"(tau_source = {derived['tau_source']}; Table I τ = {derived['tau_table']:.4g}"
            + (f", paper τ = {derived['tau_paper']:.3g}" if derived["tau_paper"] else "")
            + ")",
            f"  K = {derived['gain']:.5g}, Φ̄ = {derived['phi_bar']:.4g}, ζ = {derived['zeta']:g}"
            f", L/l = {derived['length_ratio']:.4g}",
        ]
    else:
        lines += [
            f"  τ = {derived['tau']:.4g}, ζ = {derived['zeta']:g}, K = {derived['gain']:g},"
            f" L/l = {derived['length_ratio']:g}"
        ]
    lines += [
        f"  regime: {derived['regime']} (τ·ν_max = {derived['tau_times_nu_max']:.3g}, "
        f"τ·α₁² = {derived['tau_times_alpha1_sq']:.3g}; ν_max = {plan.nu_content:.4g})",
        f"  model: method = {plan.method}, N = {plan.n_modes} beam modes, "
        f"M = {plan.n_pressure_modes} pressure modes; layout {type(plan.model.layout).__name__},"
        f" inlet {type(plan.inlet).__name__}",
    ]
    estimate = plan.beam.get("estimate")
    lines.append(
        f"  beam: {plan.model.beam} (requested {plan.tables['solver']['beam']}; estimated "
        "Euler–Bernoulli error "
        + ("not estimated: no r², s²" if estimate is None else f"{estimate:.2e}")
        + f", target {plan.tables['solver']['accuracy']:g})"
    )
    for key, why in plan.choices.items():
        lines.append(f"    {key}: {why}")
    print("\n".join(lines))
    return 0


# --------------------------------------------------------------------------------------------
# reproduce


def _cmd_reproduce(args) -> int:
    from ._app._paper_figures import reproduce

    def progress(name, seconds):
        print(f"  {name}.png  ({seconds:.1f} s)")

    out = _out_path(args, Path("efn_out") / "reproduce")
    done = reproduce(out, force=args.force, progress=progress)
    print(
        f"efn-jax reproduce: {len(done['figures'])} figures → {done['out']} "
        f"[{done['wall_s']:.1f} s]"
    )
    return 0


# --------------------------------------------------------------------------------------------
# design and fit


def _cmd_design(args) -> int:
    from ._app._runs import run_design_scene

    out = _out_path(args, Path("design_out") / Path(args.scene).stem)
    from ._core._resources import ResourceError

    try:
        result = run_design_scene(
            args.scene, out, resume=args.resume, overrides=args.set, force=args.force
        )
    except (ResourceError, ValueError) as err:
        # A value the scene passed to the design library that it refuses (a range, a resource
        # estimate): an input fault, one line. Scene, output and checkpoint errors are ValueErrors already one line.
        from ._app._keys import SceneError
        from ._io._files import CheckpointError, OutputError

        if isinstance(err, SceneError | OutputError | CheckpointError):
            raise
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(f"{args.scene}: [design]: {first}") from None
    print(f"efn-jax design: {args.scene} → {out}")
    from ._app._studies import headline

    if result.get("kind", "design") != "design":
        print(f"  {result['kind']} done in {result['wall_s']:.1f} s")
        for line in headline(result):
            print(line)
        return 0
    print(
        f"  status {result['status']} after {result['steps']} steps "
        f"({result['wall_time_s']:.1f} s, of which compile {result['compile_time_s']:.1f} s)"
    )
    for line in headline(result):
        print(line)
    for stage in ("initial", "final", "mode_isolating_reference"):
        if stage in result:
            values = ", ".join(
                f"{k} {v:.3g}" for k, v in result[stage].items() if isinstance(v, int | float)
            )
            print(f"  {stage}: {values}")
    if "closed" in result.get("verification", {}):
        check = result["verification"]
        print(
            f"  leakage from a {check['method']} time response: {check['time']:.3g} "
            f"(closed form {check['closed']:.3g}, relative difference "
            f"{check['relative_difference']:.1e})"
        )
    return 0


def _cmd_fit(args) -> int:
    from ._app._runs import run_fit_scene

    out = _out_path(args, Path("efn_out") / f"{Path(args.scene).stem}_fit")
    result = run_fit_scene(
        args.scene, args.data, out, args.set, force=args.force, strict=args.strict
    )
    summary = result["summary"]
    for warning in summary["warnings"]:
        print(f"efn-jax fit: warning: {warning}", file=sys.stderr)
    print(f"efn-jax fit: {args.scene} with {args.data} → {out}")
    for name, value in summary["estimates"].items():
        print(f"  {name} = {value:.6g} ± {summary['stderr'][name]:.2g}")
    files = result.get("files", {})
    for path in files.values() if isinstance(files, dict) else files:
        print(f"  wrote {path}")
    return 0


# --------------------------------------------------------------------------------------------
# entry point


def _output_args(p, default):
    p.add_argument("--out", metavar="DIR", help=f"output folder (default: {default})")
    p.add_argument(
        "--force",
        action="store_true",
        help="reuse a non-empty output folder: replace the files efn-jax wrote there "
        "(listed in its .efn_jax_manifest.json); no other file is touched",
    )


def _set_arg(p):
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scene value with a dotted key, e.g. --set "
        "fluid.name=air --set output.t_end=10 (values are TOML literals, "
        "else strings); repeatable",
    )


def _scene_args(p):
    p.add_argument(
        "scene",
        nargs="?",
        default=None,
        help="scene file (TOML); default: the embedded default scene (Table I "
        "actuator, water, 1 bar step, tip response and FRF)",
    )
    _set_arg(p)


def _add_run(sub, common):
    run = sub.add_parser(
        "run",
        parents=[common],
        help="run a scene",
        description="Run a scene and write CSV, PNG and summary.json.",
    )
    _scene_args(run)
    _output_args(run, "efn_out/<scene name>")
    run.set_defaults(func=_cmd_run)


def _add_reproduce(sub, common):
    rep = sub.add_parser(
        "reproduce",
        parents=[common],
        help="regenerate the paper's figures",
        description="Regenerate Figs. 2, 3, 4 and a stepped-sine Fig. 6, each "
        "PNG with a JSON note of its parameters.",
    )
    _output_args(rep, "efn_out/reproduce")
    rep.set_defaults(func=_cmd_reproduce)


def _add_info(sub, common):
    info = sub.add_parser(
        "info",
        parents=[common],
        help="derived groups and model choice",
        description="Print the derived groups (Ω, f₁, τ, regime) and the "
        "model a scene would use (method, N, M).",
    )
    _scene_args(info)
    info.add_argument("--json", action="store_true", help="print JSON instead of text")
    info.set_defaults(func=_cmd_info)


def _add_design(sub, common):
    design = sub.add_parser(
        "design",
        parents=[common],
        help="optimise a channel layout from a design scene",
        description="Optimise the channel layout of a scene with a [design] table "
        "(see design/README.md); writes the layout (CSV, JSON), summary.json and figures, "
        "checkpointing as it goes.",
    )
    design.add_argument("scene", help="design scene file (TOML)")
    _set_arg(design)
    _output_args(design, "design_out/<scene name>")
    design.add_argument(
        "--resume",
        action="store_true",
        help="continue from the last checkpoint in the output folder",
    )
    design.set_defaults(func=_cmd_design)


def _add_fit(sub, common):
    fit = sub.add_parser(
        "fit",
        parents=[common],
        help="calibrate ζ, gain and τ against a measured response",
        description="Least-squares fit of the parameters named in the scene's [fit] table "
        "to a measured tip time series or stepped-sine FRF (docs/fit.md).",
    )
    fit.add_argument("scene", help="scene file (TOML) with a [fit] table")
    fit.add_argument("--data", required=True, metavar="FILE.csv", help="measured data (CSV)")
    _set_arg(fit)
    _output_args(fit, "efn_out/<scene name>_fit")
    fit.add_argument(
        "--strict",
        action="store_true",
        help="fail (exit 2, nothing written) when the fit has warnings: a parameter on its "
        "bound, a residual far above the noise, implausible data for the stated units",
    )
    fit.set_defaults(func=_cmd_fit)


#: The subcommands, in the order of ``efn-jax --help``: each adds its parser.
_COMMANDS = (_add_run, _add_reproduce, _add_info, _add_design, _add_fit)


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", help="show the traceback of an internal error"
    )
    parser = argparse.ArgumentParser(
        prog="efn-jax",
        description="Soft beam actuator with an embedded fluidic network (Gamus et al. 2018): "
        "run scenes, reproduce the paper's figures.",
        epilog="Scene reference: docs/scenes.md. Exit codes: 0 ok, 2 bad input, 1 internal error.",
        parents=[common],
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add in _COMMANDS:
        add(sub, common)
    return parser


def _enable_compilation_cache(jax) -> None:
    """The persistent compilation cache of the CLI (module docstring); never fatal."""
    import os

    if os.environ.get("EFN_JAX_NO_CACHE", "") not in ("", "0"):
        return
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return  # the user's own cache and thresholds, as JAX reads them
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = Path(base) / "efn_jax" / "jax"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    jax.config.update("jax_compilation_cache_dir", str(path))
    # Cache every compilation: a run is dozens of small ones besides the model's.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def main(argv=None) -> int:
    """Entry point of ``efn-jax``; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    # float64 throughout: the CLI reports numbers, not a training loop.
    import logging

    logging.getLogger("jax._src.xla_bridge").setLevel(logging.ERROR)
    # A run-time check that fires inside a host callback is logged with its traceback by JAX
    # ("jax.pure_callback failed") before it is raised; main() reports it in one line.
    logging.getLogger("jax._src.callback").setLevel(logging.CRITICAL)
    import jax

    jax.config.update("jax_enable_x64", True)
    _enable_compilation_cache(jax)
    from ._app._keys import SceneError
    from ._io._files import CheckpointError, OutputError

    try:
        if getattr(args, "out", None) is not None and not str(args.out).strip():
            raise InputError(
                f"--out {args.out!r}: empty folder name; give a folder (or leave --out out)"
            )
        return args.func(args)
    except (SceneError, InputError, OutputError, CheckpointError) as err:
        print(str(err), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("efn-jax: interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        from ._core._validate import error_line

        # A run-time check of a traced value (equinox.error_if) that fired under jit: JAX wraps
        # it in a JaxRuntimeError (or equinox in an EquinoxRuntimeError) whose text is a stack
        # dump; the input is at fault, so exit 2 with the check's one line.
        line = error_line(err) if isinstance(err, RuntimeError) else None
        if line is not None:
            if args.debug:
                traceback.print_exc()
            print(f"efn-jax: {line}", file=sys.stderr)
            return 2
        if args.debug:
            traceback.print_exc()
        message = str(err).splitlines()[0] if str(err) else ""
        print(
            f"efn-jax: internal error: {type(err).__name__}: {message}"
            + ("" if args.debug else " (rerun with --debug for the traceback)"),
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

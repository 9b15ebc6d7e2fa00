"""`jumboctl tune` and `jumboctl montecarlo` (thin layer over jumboctl.tune).

Errors (bad option, bad config key, unreadable file) reach jumboctl.cli.main.run, which prints
one line ``error: ...`` and exits 2.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from jumboctl._outputs import check_outputs
from jumboctl.cli._common import check_seed

EXECUTOR_HELP = "local (process pool) | process | dask | thread | serial"


def _progress(enabled: bool) -> Any:
    """A rich progress bar on stderr (a no-op callback when disabled)."""
    if not enabled:
        return None, None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    prog = Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=Console(file=sys.stderr),
        transient=True,
    )
    return prog, None


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def tune_cmd(
    scenario: Annotated[
        str | None, typer.Option("--scenario", help="scenario name or path (default paper)")
    ] = None,
    joint: Annotated[
        str | None, typer.Option("--joint", help="joint set NAME|path replacing plant.joint")
    ] = None,
    budget: Annotated[
        int | None, typer.Option("--budget", help="closed-loop runs per method")
    ] = None,
    robust: Annotated[
        str | None, typer.Option("--robust", help="worst | mean | mean+Kstd (e.g. mean+2std)")
    ] = None,
    method: Annotated[
        str | None, typer.Option("--method", help="cma | de | both (default: config or cma)")
    ] = None,
    conditions: Annotated[
        int | None, typer.Option("--conditions", help="operating conditions drawn")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="seed of optimiser and draws")] = None,
    config: Annotated[
        Path | None, typer.Option("--config", help="study TOML (jumboctl.tune TuneConfig)")
    ] = None,
    executor: Annotated[str, typer.Option("--executor", help=EXECUTOR_HELP)] = "local",
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler, e.g. tcp://HOST:8786")
    ] = None,
    workers: Annotated[int | None, typer.Option("--workers", help="worker count")] = None,
    output: Annotated[
        Path | None, typer.Option("--output", help="write the tuned factors (TOML)")
    ] = None,
    runs_out: Annotated[
        Path | None, typer.Option("--runs", help="write every run's metrics (Parquet)")
    ] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="convergence plot (PNG)")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """Tune the fuzzy PID's factors and base gains over a set of operating conditions."""
    from jumboctl._json import dump_json
    from jumboctl.errors import ParameterError
    from jumboctl.tune._executor import open_executor
    from jumboctl.tune._objective import parse_robust
    from jumboctl.tune._study import TuneConfig, load_tune_config, run_study
    from jumboctl.tune._tuned import write_tuned

    methods = {"cma": ("cma",), "de": ("de",), "both": ("cma", "de"), None: None}.get(method, ())
    if methods == ():
        raise ParameterError("--method", method, "cma, de or both")
    over: dict[str, Any] = {
        "scenario": scenario,
        "joint": joint,
        "budget": budget,
        "seed": seed,
        "methods": list(methods) if methods else None,
    }
    cfg = (
        load_tune_config(config, over)
        if config is not None
        else TuneConfig(**{k: v for k, v in over.items() if v is not None})
    )
    upd: dict[str, Any] = {}
    if robust is not None:
        mode, k = parse_robust(robust)
        upd["objective"] = cfg.objective.model_copy(update={"robust": mode, "k": k})
    if conditions is not None:
        if conditions < 1:
            raise ParameterError("--conditions", conditions, ">= 1")
        upd["conditions"] = cfg.conditions.model_copy(update={"n": conditions})
    if upd:
        cfg = TuneConfig(**{**cfg.model_dump(), **{k: v.model_dump() for k, v in upd.items()}})
    check_outputs(  # the output policy: not an input, not a link, suffix = type
        {"--output": output, "--runs": runs_out, "--plot": plot},
        inputs=[x for x in (config, scenario, joint) if x is not None and Path(str(x)).is_file()],
        kinds={"--output": "toml", "--runs": "parquet", "--plot": "figure"},
    )
    prog, _ = _progress(not json_out and sys.stderr.isatty())
    tasks: dict[str, Any] = {}

    def cb(method: str, runs: int, total: int) -> None:
        if prog is None:
            return
        if method not in tasks:
            tasks[method] = prog.add_task(f"tune {method}", total=total)
        prog.update(tasks[method], completed=runs)

    with open_executor(executor, workers, scheduler) as ex:
        if prog is None:
            groups = run_study(cfg, ex, workers)
        else:
            with prog:
                groups = run_study(cfg, ex, workers, progress=cb)
    files: list[str] = []
    g0 = groups[0]
    best_method = min(g0["methods"], key=lambda m: g0["methods"][m]["objective"])
    if output is not None:
        prov = {
            "method": best_method,
            "scenarios": ", ".join(g0["scenarios"]),
            "seed": cfg.seed,
            "budget_runs": cfg.budget,
            "robust": cfg.objective.robust,
            "k": cfg.objective.k,
            "criterion": cfg.objective.criterion,
            "objective": g0["methods"][best_method]["objective"],
            "baseline_objective": g0["methods"][best_method]["baseline_objective"],
            "holdout_objective": g0["methods"][best_method]["holdout_objective"],
            "holdout_baseline": g0["holdout_baseline"],
        }
        files.append(str(write_tuned(output, g0["methods"][best_method]["best"], prov)))
    if runs_out is not None:
        from jumboctl.tune._montecarlo import write_store

        rows = [
            {"group": gi, "method": m, **r}
            for gi, g in enumerate(groups)
            for m, res in g["_results"].items()
            for r in res.runs
        ]
        files.append(str(write_store(runs_out, rows, f"tune seed {cfg.seed}")))
    if plot is not None:
        from jumboctl.tune.plots import plot_convergence

        hist = {m: [tuple(h) for h in v["history"]] for m, v in g0["methods"].items()}
        base = next(iter(g0["methods"].values()))["baseline_objective"]
        plot_convergence(hist, base, plot)
        files.append(str(plot))
    if json_out:
        typer.echo(dump_json(_clean({"groups": groups, "files": files}), indent=1))
        return
    for g in groups:
        typer.echo(f"scenarios {', '.join(g['scenarios'])}: {g['conditions']} tuning and "
                   f"{g['holdout_conditions']} held-out conditions")  # fmt: skip
        typer.echo(f"  baseline (scenario factors) held-out objective {g['holdout_baseline']:.5g}")
        for m, r in g["methods"].items():
            typer.echo(
                f"  {m:4s} runs {r['runs_used']:6d}  objective {r['baseline_objective']:.5g} -> "
                f"{r['objective']:.5g}  held-out {r['holdout_objective']:.5g} "
                f"({r['holdout_improvement_pct']:+.1f} %)"
            )
            for k, v in r["best"].items():
                typer.echo(f"      {k:26s} {v:.6g}")
    for f in files:
        typer.echo(f"wrote {f}")


def montecarlo_cmd(
    scenario: Annotated[str, typer.Argument(help="scenario name or path")],
    runs: Annotated[int, typer.Option("--runs", help="number of runs N")] = 100,
    vary: Annotated[
        list[str] | None,
        typer.Option("--vary", help="KEY=uniform(a,b)|loguniform(a,b)|normal(mu,sd)|triangular"),
    ] = None,
    controller: Annotated[str, typer.Option("--controller", help="fuzzy | pid")] = "fuzzy",
    sampler: Annotated[str, typer.Option("--sampler", help="random | lhs")] = "random",
    seed: Annotated[int, typer.Option("--seed", help="sampling seed")] = 0,
    executor: Annotated[str, typer.Option("--executor", help=EXECUTOR_HELP)] = "local",
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler, e.g. tcp://HOST:8786")
    ] = None,
    workers: Annotated[int | None, typer.Option("--workers", help="worker count")] = None,
    chunk: Annotated[int | None, typer.Option("--chunk", help="runs per task")] = None,
    output: Annotated[
        Path | None, typer.Option("--output", help="Parquet store (one row a run)")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="skip the runs already in --output")
    ] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="directory for the figures")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
    progress: Annotated[bool, typer.Option("--progress/--no-progress", help="progress bar")] = True,
) -> None:
    """Monte Carlo study: N runs with sampled parameters; distributions of the metrics."""
    import numpy as np

    from jumboctl._json import dump_json
    from jumboctl.errors import ParameterError
    from jumboctl.sim import load_scenario
    from jumboctl.tune._executor import open_executor
    from jumboctl.tune._montecarlo import MC_METRICS, montecarlo, parse_vary

    if not vary:
        raise ParameterError("--vary", None, "at least one KEY=DIST(ARGS)")
    if resume and output is None:
        raise ParameterError("--resume", True, "only with --output")
    dists = dict(parse_vary(v) for v in vary)
    check_seed(seed)
    check_outputs(
        {"--output": output, "--plot": None if plot is None else plot / "histograms.png"},
        inputs=[scenario] if Path(scenario).is_file() else [],
        kinds={"--output": "parquet"},
    )
    if plot is not None and plot.exists() and not plot.is_dir():
        raise OSError(20, "not a directory (--plot takes a directory for the figures)", str(plot))
    sc = load_scenario(scenario)
    prog, _ = _progress(progress and not json_out and sys.stderr.isatty())
    cb = None
    if prog is not None:
        task = prog.add_task("runs", total=runs)

        def cb(done: int, total: int) -> None:
            prog.update(task, completed=done)

        prog.start()
    try:
        with open_executor(executor, workers, scheduler) as ex:
            res = montecarlo(
                sc, dists, runs, ex, controller, seed, sampler, output, resume, chunk, workers,
                progress=cb,
            )  # fmt: skip
    finally:
        if prog is not None:
            prog.stop()
    files = [str(output)] if output is not None else []
    summary: dict[str, Any] = {}
    for m in MC_METRICS:
        v = res.column(f"metric.{m}")
        v = v[np.isfinite(v)]
        summary[m] = (
            {
                "mean": float(np.mean(v)),
                "std": float(np.std(v)),
                "p05": float(np.percentile(v, 5)),
                "p50": float(np.percentile(v, 50)),
                "p95": float(np.percentile(v, 95)),
            }
            if v.size
            else None
        )
    if plot is not None:
        from jumboctl.tune.plots import plot_histograms, plot_scatter, plot_tornado

        params = {k: res.column(f"param.{k}") for k in dists}
        cols = {m: res.column(f"metric.{m}") for m in MC_METRICS}
        files.append(str(plot_path(plot, "histograms.png")))
        plot_histograms(cols, files[-1])
        for m in ("itae_step", "disturbance_peak"):
            files.append(str(plot_path(plot, f"scatter_{m}.png")))
            plot_scatter(params, cols[m], m, files[-1])
            files.append(str(plot_path(plot, f"tornado_{m}.png")))
            plot_tornado(params, cols[m], m, files[-1])
    failed = [
        {"run_id": r["run_id"], "status": r["status"], "reason": r["reason"]}
        for r in res.rows
        if r["status"] != "ok"
    ]
    if json_out:
        out = {
            "scenario": sc.name,
            "runs": len(res.rows),
            "ran": res.ran,
            "skipped": res.skipped,
            "status": res.status_counts(),
            "not_ok": failed[:100],
            "metrics": summary,
            "files": files,
        }
        typer.echo(dump_json(_clean(out), indent=1))
        return
    typer.echo(f"scenario {sc.name}: {len(res.rows)} runs ({res.ran} run now, {res.skipped} "
               f"resumed), status {res.status_counts()}")  # fmt: skip
    for m, s in summary.items():
        if s is not None:
            typer.echo(f"  {m:26s} mean {s['mean']:.4g}  std {s['std']:.3g}  "
                       f"p05 {s['p05']:.4g}  p95 {s['p95']:.4g}")  # fmt: skip
    for f in failed[:10]:
        typer.echo(f"  run {f['run_id']}: {f['status']}: {f['reason']}")
    for f in files:
        typer.echo(f"wrote {f}")


def plot_path(directory: Path, name: str) -> Path:
    """directory/name (the directory is created by the plot writer)."""
    return Path(directory) / name


def register(app: typer.Typer) -> None:
    """Add the top-level commands `tune` and `montecarlo`."""
    app.command("tune")(tune_cmd)
    app.command("montecarlo")(montecarlo_cmd)

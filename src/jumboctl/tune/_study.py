"""A tuning study as validated data (TOML or keyword arguments) and its execution.

TuneConfig keys (unknown keys rejected; a bad value raises ParameterError naming the key):
scenario (name or path) or scenarios (several joints; ``shared`` true tunes one set of factors
for all, false tunes each alone), joint (replace the scenario's plant.joint), duration and
disturbance_t0 (shorten the runs, s), variables, spread, bounds {name: [lo, hi]}, methods
('cma', 'de'), budget (runs per method), popsize, seed, sigma0, [conditions] and [holdout]
(jumboctl.tune.ConditionSpec, default DEFAULT_CONDITIONS; the held-out set defaults to the
tuning spec with seed + 1),
[objective] (jumboctl.tune.ObjectiveSpec).

run_study(cfg, executor) tunes with each method at the same budget and evaluates the baseline
(the scenario's own factors: the paper's hand-picked ones) and each tuned set on the held-out
conditions, which the tuner never saw.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from jumboctl._config import StrictModel, load_toml, validate
from jumboctl.errors import ParameterError
from jumboctl.tune._conditions import ConditionSpec, draw_conditions
from jumboctl.tune._objective import ObjectiveSpec
from jumboctl.tune._space import VARIABLES, design_space
from jumboctl.tune._tuner import TuneResult, evaluate_design, tune

VariableName = Literal["ke", "kec", "k1", "k2", "k3", "kp", "ki", "kd"]


#: Default tuning conditions: load mass x0.5..2, oil 0..70 C, valve flow +-10 %, friction x0.5..2.
DEFAULT_CONDITIONS = ConditionSpec(
    n=6,
    mass_factor=(0.5, 2.0),
    t_oil=(273.15, 343.15),
    q_nominal_factor=(0.9, 1.1),
    friction_factor=(0.5, 2.0),
)


class TuneConfig(StrictModel):
    """A tuning study (module docstring)."""

    scenario: str = "paper"
    scenarios: tuple[str, ...] = ()
    shared: bool = True
    joint: str | None = None
    duration: float | None = Field(None, gt=0.0, le=3600.0)
    disturbance_t0: float | None = Field(None, ge=0.0, le=3600.0)
    variables: tuple[VariableName, ...] = VARIABLES  # type: ignore[assignment]
    spread: float = Field(3.0, gt=1.0, le=1000.0)
    bounds: dict[str, tuple[float, float]] = Field(default_factory=dict)
    methods: tuple[Literal["cma", "de"], ...] = ("cma",)
    budget: int = Field(240, ge=1, le=10_000_000)
    popsize: int = Field(6, ge=4, le=10000)
    seed: int = Field(0, ge=0, le=2**31 - 1)
    sigma0: float = Field(0.25, gt=0.0, le=1.0)
    conditions: ConditionSpec = DEFAULT_CONDITIONS
    holdout: ConditionSpec | None = None
    objective: ObjectiveSpec = ObjectiveSpec()

    @model_validator(mode="after")
    def _consistent(self) -> TuneConfig:
        """Contradictions the field ranges cannot catch (ParameterError naming the key)."""
        if self.scenarios and self.scenario != "paper" and self.scenario not in self.scenarios:
            why = f"one of scenarios {list(self.scenarios)} (or leave it out)"
            raise ParameterError("scenario", self.scenario, why)
        for key, seq in (("variables", self.variables), ("methods", self.methods),
                         ("scenarios", self.scenarios)):  # fmt: skip
            dup = sorted({v for v in seq if seq.count(v) > 1})
            if dup:
                raise ParameterError(key, dup, "each entry once")
        if not self.variables:
            raise ParameterError("variables", [], f"at least one of {', '.join(VARIABLES)}")
        if not self.methods:
            raise ParameterError("methods", [], "at least one of cma, de")
        for key, (lo, hi) in self.bounds.items():
            if key not in self.variables:
                why = f"bounds of a tuned variable: {', '.join(self.variables)}"
                raise ParameterError(f"bounds.{key}", [lo, hi], why)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
                raise ParameterError(f"bounds.{key}", [lo, hi], "0 <= lo < hi, finite")
        if "de" in self.methods and self.budget < self.popsize:
            raise ParameterError("budget", self.budget,
                                 f">= popsize = {self.popsize} (one generation)")  # fmt: skip
        if self.holdout is not None and self.holdout == self.conditions:
            why = "other conditions than the tuning ones (another seed)"
            raise ParameterError("holdout", "the same as conditions", why)
        return self


def load_tune_config(path: str | Path, overrides: Mapping[str, Any] | None = None) -> TuneConfig:
    """A TuneConfig from a TOML file, with top-level overrides (e.g. from the CLI) applied."""
    data = load_toml(path)
    data.update({k: v for k, v in (overrides or {}).items() if v is not None})
    return validate(TuneConfig, data, source=path)


def study_scenarios(cfg: TuneConfig) -> list[Any]:
    """The scenarios of the study with joint / duration / disturbance_t0 applied."""
    from jumboctl.sim import load_scenario

    names = list(cfg.scenarios) or [cfg.scenario]
    out = []
    for name in names:
        sc = load_scenario(name)
        upd: dict[str, Any] = {}
        if cfg.joint is not None:
            upd["plant.joint"] = cfg.joint
        if cfg.duration is not None:
            upd["duration"] = cfg.duration
        if cfg.disturbance_t0 is not None:
            upd["disturbance.t0"] = cfg.disturbance_t0
        out.append(sc.with_updates(upd) if upd else sc)
    return out


def _study_one(
    scs: list[Any], cfg: TuneConfig, executor: Executor, workers: int | None,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, Any]:  # fmt: skip
    from jumboctl.sim._batch import configure

    _, joint = configure(scs[0], {})
    space = design_space(scs[0], joint, cfg.variables, cfg.spread, overrides=cfg.bounds)
    conds = draw_conditions(cfg.conditions, joint)
    hold_spec = cfg.holdout or cfg.conditions.model_copy(update={"seed": cfg.conditions.seed + 1})
    hold = draw_conditions(hold_spec, joint)
    base = {v.key: v.nominal for v in space.variables}
    f_hold_base, _ = evaluate_design(scs, base, hold, executor, cfg.objective)
    results: dict[str, TuneResult] = {}
    out: dict[str, Any] = {
        "scenarios": [s.name for s in scs],
        "variables": [
            {"key": v.key, "lo": v.lo, "hi": v.hi, "log": v.log, "nominal": v.nominal}
            for v in space.variables
        ],
        "conditions": len(conds),
        "holdout_conditions": len(hold),
        "baseline": base,
        "holdout_baseline": f_hold_base,
        "methods": {},
    }
    for method in cfg.methods:
        cb = None if progress is None else functools.partial(progress, method)
        r = tune(
            scs, space, conds, executor, cfg.budget, cfg.objective, method, cfg.popsize,
            cfg.seed, cfg.sigma0, workers=workers, progress=cb,
        )  # fmt: skip
        results[method] = r
        f_hold, _ = evaluate_design(scs, r.best, hold, executor, cfg.objective)
        out["methods"][method] = {
            "best": r.best,
            "objective": r.f_best,
            "baseline_objective": r.f_baseline,
            "holdout_objective": f_hold,
            "holdout_improvement_pct": 100.0 * (f_hold_base - f_hold) / f_hold_base,
            "runs_used": r.runs_used,
            "history": [list(h) for h in r.history],
        }
    out["_results"] = results
    return out


def run_study(
    cfg: TuneConfig, executor: Executor, workers: int | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Run the study (module docstring): one entry per tuned group (all, or each scenario).

    Each entry: scenarios, variables with bounds, baseline values, held-out objective of the
    baseline, and per method the best values, tuning and held-out objectives, improvement on
    the held-out set (%), runs used and history; '_results' holds the TuneResult objects.
    """
    scs = study_scenarios(cfg)
    groups = [scs] if cfg.shared else [[s] for s in scs]
    return [_study_one(g, cfg, executor, workers, progress) for g in groups]

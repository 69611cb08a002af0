"""The model settings of a run: a config's model section, its overrides and one weather scenario
as :class:`~ttpace.params.model_params.ModelParams`, and the check of them all that the workflow
makes when Snakemake reads it (before any job, and again in every job of a cluster run: no
simulator is imported here).
"""

from __future__ import annotations

from ttpace.base.errors import InputError
from ttpace.params.config import Config
from ttpace.params.model_params import ModelParams, parse_params


def model_params(cfg: Config, weather: str | None = None, pairs=(), where="--param",
                 source="config", forecast_ok=False) -> ModelParams:
    """ModelParams of a run: the model section, its overrides, one weather scenario, then ``--param`` pairs.

    ``source`` names where ``cfg`` came from in a message (the ``--settings`` file). A scenario
    with a forecast gives its parameters without wind, air or rain (the forecast's model gives
    those: :func:`ttpace.planning.plans.scenario_forecast`); ``forecast_ok`` False refuses one, for a command that
    would race it in calm air."""
    m = cfg.model
    base = parse_params({"physics": m.physics, "fatigue": m.fatigue}, where=f"{source}: model")
    base = parse_params(dict(m.overrides), base, where=f"{source}: model.overrides")
    if weather is not None:
        if weather not in cfg.weather:
            raise InputError("--weather", weather, f"not a weather scenario (known: {', '.join(cfg.weather)})")
        w = cfg.weather[weather]
        if w.forecast is not None and not forecast_ok:
            raise InputError("--weather", weather, "races a forecast, which this command does not (it would race "
                             "calm air): use a scenario of constant weather")
        base = parse_params(w.model_dump(exclude_none=True, exclude={"forecast", "start", "courses"}), base,
                            where=f"{source}: weather.{weather}")
    return parse_params(list(pairs), base, where=where)


def check_config(cfg: Config):
    """Everything about a config that the plan stage would find wrong, found before any job runs."""
    for weather in cfg.weather:
        model_params(cfg, weather, forecast_ok=True)
    parse_params(dict(cfg.validation.paper_model), where="config: validation.paper_model")

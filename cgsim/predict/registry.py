"""Predictors by name: ``make_predictor("nearest")``, ``make_predictor("diffusion", path=...)``.

Two kinds: the predictors that compete (``predictor_names``: baselines and the learned model,
the ones ``cgsim predictor eval`` compares) and references that read the true map
(``reference_names``: ``truth``, a ceiling for flights, never a result).
"""

from __future__ import annotations

from collections.abc import Callable

from cgsim.errors import ConfigError
from cgsim.predict.base import MapPredictor
from cgsim.predict.baselines import BaseRatePrior, NearestInpaint, UnknownAsFree
from cgsim.predict.truth import TruthPredictor


def _diffusion(**kwargs) -> MapPredictor:
    from cgsim.predict.diffusion import DiffusionPredictor  # torch only when asked for

    return DiffusionPredictor.load(**kwargs)


PREDICTORS: dict[str, Callable[..., MapPredictor]] = {
    "unknown_as_free": UnknownAsFree,
    "base_rate": BaseRatePrior,
    "nearest": NearestInpaint,
    "diffusion": _diffusion,
}

REFERENCES: dict[str, Callable[..., MapPredictor]] = {
    "truth": TruthPredictor,
}
"""Predictors that read the true map (``cgsim.predict.base.ReferencePredictor``)."""


def predictor_names() -> list[str]:
    """The predictors that compete (references excluded)."""
    return list(PREDICTORS)


def reference_names() -> list[str]:
    return list(REFERENCES)


def make_predictor(name: str, **kwargs) -> MapPredictor:
    """Build the predictor called ``name`` (keyword arguments go to its constructor/loader)."""
    factory = PREDICTORS.get(name) or REFERENCES.get(name)
    if factory is None:
        known = predictor_names() + reference_names()
        raise ConfigError(f"unknown predictor {name!r}; known: {known}")
    return factory(**kwargs)

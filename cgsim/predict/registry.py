"""Predictors by name: ``make_predictor("nearest")``, ``make_predictor("diffusion", path=...)``.

Two kinds: the predictors that compete (``predictor_names``: baselines and the learned model,
the ones ``cgsim predictor eval`` compares) and references that read the true map
(``reference_names``: ``truth``, a ceiling for flights, and ``completion``, which draws a true
structure whole once a few of its cells are sensed, and ``twin``, the posterior over a family
world and its open/closed twin; never results). A predictor of one's own is
named by its factory, ``make_predictor("package.module:factory", **options)`` (docs/predictors.md):
the factory is imported, called with the options and must return a :class:`MapPredictor`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cgsim.errors import ConfigError
from cgsim.predict.base import MapPredictor
from cgsim.predict.baselines import BaseRatePrior, NearestInpaint, UnknownAsFree
from cgsim.predict.completion import CompletionPredictor
from cgsim.predict.truth import TruthPredictor
from cgsim.predict.twin import TwinPredictor
from cgsim.registry import Registry

PredictorFactory = Callable[..., MapPredictor]


def _diffusion(**kwargs: Any) -> MapPredictor:
    from cgsim.predict.diffusion import DiffusionPredictor  # torch only when asked for

    return DiffusionPredictor.load(**kwargs)


PREDICTORS: Registry[PredictorFactory] = Registry("predictor", import_paths=True)
"""Every predictor by name, the references (:data:`REFERENCES`) included (a ``"module:factory"``
reference is imported)."""
PREDICTORS.register("unknown_as_free", UnknownAsFree)
PREDICTORS.register("base_rate", BaseRatePrior)
PREDICTORS.register("nearest", NearestInpaint)
PREDICTORS.register("diffusion", _diffusion)
PREDICTORS.register("truth", TruthPredictor)
PREDICTORS.register("completion", CompletionPredictor)
PREDICTORS.register("twin", TwinPredictor)

REFERENCES = frozenset({"truth", "completion", "twin"})
"""Predictors that read the true map (``cgsim.predict.base.ReferencePredictor``): never a result."""


def predictor_names() -> list[str]:
    """The predictors that compete (references excluded)."""
    return [name for name in PREDICTORS.names() if name not in REFERENCES]


def reference_names() -> list[str]:
    return [name for name in PREDICTORS.names() if name in REFERENCES]


def make_predictor(name: str, **kwargs: Any) -> MapPredictor:
    """Build the predictor called ``name``, a registered name or a ``"package.module:factory"``
    reference (keyword arguments go to its constructor/loader/factory)."""
    predictor = PREDICTORS.get(name)(**kwargs)
    return check_predictor(predictor, f"predictor {name!r}")


def check_predictor(predictor: object, what: str) -> MapPredictor:
    """``predictor`` if it is a :class:`MapPredictor` (a ``name`` and a ``predict`` method), else
    a ConfigError that starts with ``what``."""
    if not isinstance(predictor, MapPredictor) or not callable(predictor.predict):
        raise ConfigError(
            f"{what}: got {type(predictor).__name__} {_short_repr(predictor)}, not a map predictor "
            "(it needs a `name` and a `predict(context, region, k, rng)` method returning a "
            "Prediction; docs/predictors.md)"
        )
    if not isinstance(predictor.name, str) or not predictor.name:
        raise ConfigError(f"{what}: its `name` must be a non-empty string, got {predictor.name!r}")
    return predictor


def _short_repr(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."

"""Predictors by name: ``make_predictor("nearest")``, ``make_predictor("diffusion", path=...)``.

Two kinds: the predictors that compete (``predictor_names``: baselines and the learned model,
the ones ``cgsim predictor eval`` compares) and references that read the true map
(``reference_names``: ``truth``, a ceiling for flights, and ``completion``, which draws a true
structure whole once a few of its cells are sensed; never results).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cgsim.predict.base import MapPredictor
from cgsim.predict.baselines import BaseRatePrior, NearestInpaint, UnknownAsFree
from cgsim.predict.completion import CompletionPredictor
from cgsim.predict.truth import TruthPredictor
from cgsim.registry import Registry

PredictorFactory = Callable[..., MapPredictor]


def _diffusion(**kwargs: Any) -> MapPredictor:
    from cgsim.predict.diffusion import DiffusionPredictor  # torch only when asked for

    return DiffusionPredictor.load(**kwargs)


PREDICTORS: Registry[PredictorFactory] = Registry("predictor")
"""Every predictor by name, the references (:data:`REFERENCES`) included."""
PREDICTORS.register("unknown_as_free", UnknownAsFree)
PREDICTORS.register("base_rate", BaseRatePrior)
PREDICTORS.register("nearest", NearestInpaint)
PREDICTORS.register("diffusion", _diffusion)
PREDICTORS.register("truth", TruthPredictor)
PREDICTORS.register("completion", CompletionPredictor)

REFERENCES = frozenset({"truth", "completion"})
"""Predictors that read the true map (``cgsim.predict.base.ReferencePredictor``): never a result."""


def predictor_names() -> list[str]:
    """The predictors that compete (references excluded)."""
    return [name for name in PREDICTORS.names() if name not in REFERENCES]


def reference_names() -> list[str]:
    return [name for name in PREDICTORS.names() if name in REFERENCES]


def make_predictor(name: str, **kwargs: Any) -> MapPredictor:
    """Build the predictor called ``name`` (keyword arguments go to its constructor/loader)."""
    return PREDICTORS.get(name)(**kwargs)

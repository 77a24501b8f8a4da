"""`cgsim predictor train|eval`: train the diffusion map predictor, evaluate all predictors."""

from __future__ import annotations

import argparse

from cgsim import strict_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("predictor", help="train / evaluate the map predictor")
    psub = p.add_subparsers(dest="predictor_command", metavar="ACTION", required=True)

    t = psub.add_parser("train", help="train the diffusion predictor (resumable)")
    t.add_argument("--config", help="TOML config ([model], [sampler], [data], [train] tables)")
    t.add_argument("--steps", type=int, help="total optimiser steps (overrides train.steps)")
    t.add_argument(
        "--max-minutes", type=float, help="stop (and checkpoint) after this many minutes"
    )
    t.add_argument("--resume", action="store_true", help="continue from train.run_dir/last.pt")
    t.set_defaults(func=_train)

    e = psub.add_parser("eval", help="score every predictor on validation tiles, write JSON + PNG")
    e.add_argument("--out", default="logs/predictor_eval", help="output folder")
    e.add_argument("--checkpoint", help="checkpoint to evaluate (default: the committed one)")
    e.add_argument(
        "--tiles", type=int, default=100, help="validation tiles per family (real, generated)"
    )
    e.add_argument("--k", type=int, default=4, help="samples per prediction")
    e.add_argument("--no-scale-study", action="store_true", help="skip the 0.1 m/cell evaluation")
    e.set_defaults(func=_eval)


def _train(args: argparse.Namespace) -> int:
    from cgsim.predict.config import load_config
    from cgsim.predict.train import train

    cfg = load_config(args.config)
    if args.steps is not None:
        cfg.train.steps = args.steps
        cfg.validate("--steps")
    result = train(cfg, resume=args.resume, max_minutes=args.max_minutes)
    print(
        strict_json.dumps(
            {
                "steps": result.steps,
                "minutes": round(result.minutes, 2),
                "val_brier_unobserved": round(result.val_brier, 4),
            }
        )
    )
    return 0


def _eval(args: argparse.Namespace) -> int:
    from cgsim.predict.evaluate import EvalConfig, run_eval

    cfg = EvalConfig(
        out_dir=args.out,
        checkpoint=args.checkpoint,
        tiles_per_family=args.tiles,
        k=args.k,
        scale_study=not args.no_scale_study,
    )
    report = run_eval(cfg)
    print(strict_json.dumps(report["summary"], indent=2))
    return 0

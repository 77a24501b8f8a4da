"""A tiny predictor config on tiny generated data, for the tests that train or distill.

32-cell tiles, 8 base channels, two sampler steps, three tiles from each of two generated maps
per kind: a training step takes milliseconds on one CPU thread.
"""

from __future__ import annotations

from pathlib import Path

SPLIT = """
[real]
train = []
val = []

[generated]
kinds = ["dead_end", "rooms"]
train_seeds = [0, 2]
val_seeds = [10000, 10001]
"""

CONFIG = """
[model]
tile = 32
base_channels = 8
time_dim = 16

[sampler]
steps = 2
stride = 24

[data]
split_file = "{split}"
cache_dir = "{root}/cache"
tiles_per_generated_map = 3

[train]
{train}
"""


def write_tiny_config(root: Path, train: str, name: str = "train.toml") -> Path:
    """Write the split and a config whose ``[train]`` table holds ``train`` (TOML lines) under
    ``root``; returns the config's path."""
    root.mkdir(parents=True, exist_ok=True)
    split = root / "split.toml"
    split.write_text(SPLIT)
    path = root / name
    path.write_text(CONFIG.format(split=split, root=root, train=train))
    return path

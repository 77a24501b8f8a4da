"""The one-step sampler (``cg_fast``) and the distillation that trains a one-step student.

With ``steps = 1`` a prediction is one network evaluation per chain: ``prob`` must stay the
first step's output (the same as the 4-step ``cg`` preset's), the samples each chain's output
thresholded, and their majority close to the 4-step samples' on the dead-end approaches (measured
numbers beside each threshold; docs/notes/predictor-steps.md). The distillation's input must be
exactly the sampler's first step, its loss zero for a student equal to its teacher, and a run
resumable and loadable (a tiny teacher on tiny data, so the file runs in seconds).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from support.predictor_configs import write_tiny_config

from cgsim.errors import CheckpointError, ConfigError
from cgsim.mapping.context import FREE, OCCUPIED, UNKNOWN, ContextMap
from cgsim.planning import load_planner_config
from cgsim.predict.config import ModelConfig, PredictorConfig, load_config
from cgsim.predict.diffusion import DiffusionPredictor, sample_tiles, save_checkpoint
from cgsim.predict.distill import DistillConfig, distill, distill_loss, first_step_input
from cgsim.predict.model import DenoiserUNet
from cgsim.predict.probe import DEAD_ENDS, ApproachProbeConfig, approach_context, find_trap
from cgsim.world.presets import load_world

CPU = torch.device("cpu")
MIN_VOTE_AGREEMENT = 0.93
"""Share of the unobserved cells of the dead-end approaches (4 presets, 2 and 0 m before the
mouth) where the majority of 4 one-step samples equals that of 4 four-step samples from the same
seed: measured 0.962 (four-step samples of another seed agree with them on 0.954)."""


@pytest.fixture(scope="module")
def one_and_four() -> tuple[DiffusionPredictor, DiffusionPredictor]:
    threads = torch.get_num_threads()
    pair = (
        DiffusionPredictor.load(device=CPU, steps=1),
        DiffusionPredictor.load(device=CPU, steps=4),
    )
    torch.set_num_threads(threads)
    return pair


def random_context(shape=(100, 77), seed=0) -> ContextMap:
    rng = np.random.default_rng(seed)
    ctx = ContextMap(shape, 0.2)
    ctx.state = rng.choice([UNKNOWN, FREE, OCCUPIED], size=shape, p=[0.6, 0.3, 0.1]).astype(np.int8)
    return ctx


def test_one_step_shapes_observed_cells_and_seeded_determinism(one_and_four):
    one, _ = one_and_four
    assert one.sampler_cfg.steps == 1
    ctx = random_context()  # 100 x 77: several overlapping windows in one batch
    region = (slice(10, 90), slice(5, 70))
    a = one.predict(ctx, region, k=3, rng=np.random.default_rng(4))
    b = one.predict(ctx, region, k=3, rng=np.random.default_rng(4))
    assert a.prob.shape == (80, 65) and a.samples.shape == (3, 80, 65)
    assert a.samples.dtype == bool and np.isfinite(a.prob).all()
    assert np.array_equal(a.prob, b.prob) and np.array_equal(a.samples, b.samples)
    known, occ = ctx.known[region], ctx.occupied[region]
    assert np.array_equal(a.prob[known], occ[known].astype(np.float32))
    assert np.array_equal(a.samples[:, known], np.broadcast_to(occ[known], (3, int(known.sum()))))
    c = one.predict(ctx, region, k=3, rng=np.random.default_rng(5))
    assert not np.array_equal(a.prob, c.prob)  # another seed, other chains


def test_one_step_probability_is_the_first_steps_and_the_samples_its_chains(one_and_four):
    one, four = one_and_four
    ctx = random_context((64, 64), seed=3)
    a = one.predict(ctx, k=4, rng=np.random.default_rng(1))
    b = four.predict(ctx, k=4, rng=np.random.default_rng(1))
    assert np.array_equal(a.prob, b.prob)  # cg_fast's belief is cg's
    tiles = ctx.state[None]
    gen = torch.Generator().manual_seed(7)
    prob, soft = sample_tiles(one.net, tiles, 4, one.sampler_cfg, gen, CPU)
    assert prob.shape == (1, 64, 64) and soft.shape == (1, 4, 64, 64)
    np.testing.assert_allclose(prob, soft.mean(1), rtol=0, atol=1e-6)
    # ... and the first step is what the distillation feeds its student and teacher
    gen = torch.Generator().manual_seed(7)
    x, value, known = first_step_input(np.repeat(tiles, 4, 0), gen, CPU)
    with torch.inference_mode():
        first = torch.sigmoid(one.net(x, value, known, torch.ones(4)))
    np.testing.assert_allclose(first.numpy(), soft[0], rtol=0, atol=1e-6)


def test_one_step_votes_agree_with_four_steps_on_the_dead_end_approaches(one_and_four):
    one, four = one_and_four
    cfg = ApproachProbeConfig()
    same = cells = spread_one = spread_four = 0
    for name in DEAD_ENDS:
        world = load_world(name)
        trap = find_trap(world, cfg.margin_m)
        start = np.asarray(world.start_xy, float)
        unit = (trap.mouth_xy - start) / np.linalg.norm(trap.mouth_xy - start)
        for d in (2.0, 0.0):
            ctx = approach_context(world, trap.mouth_xy - d * unit, cfg)
            unknown = ~ctx.known[trap.region]
            a = one.predict(ctx, trap.region, 4, np.random.default_rng(0))
            b = four.predict(ctx, trap.region, 4, np.random.default_rng(0))
            vote_a, vote_b = a.samples.mean(0) > 0.5, b.samples.mean(0) > 0.5
            same += int((vote_a == vote_b)[unknown].sum())
            cells += int(unknown.sum())
            spread_one += int((a.samples.any(0) & ~a.samples.all(0))[unknown].sum())
            spread_four += int((b.samples.any(0) & ~b.samples.all(0))[unknown].sum())
    assert same / cells >= MIN_VOTE_AGREEMENT
    # the one-step chains still differ (measured on 4.6 % of the cells; four steps 17 %): a
    # sampler that gave every chain the same noise would make them equal
    assert 0.01 * cells < spread_one < spread_four


def test_cg_fast_is_cg_with_one_sampler_step():
    cg, fast = load_planner_config("cg"), load_planner_config("cg_fast")
    assert fast.provider_options["predictor_options"] == {"steps": 1}
    assert cg.provider_options["predictor_options"] == {"steps": 4}
    same_options = {**fast.provider_options, "predictor_options": {"steps": 4}}
    assert same_options == cg.provider_options
    differs = {"name", "description", "source", "provider_options"}
    for f in dataclasses.fields(cg):
        if f.name not in differs:
            assert getattr(fast, f.name) == getattr(cg, f.name), f.name


# --- distillation -----------------------------------------------------------------------------
def tiny_teacher(root: Path) -> tuple[Path, Path]:
    """(teacher checkpoint, data config) of a tiny random network on tiny generated data."""
    data = write_tiny_config(root, "reveal_prob = 0.5", name="data.toml")
    cfg: PredictorConfig = load_config(data)
    torch.manual_seed(0)
    teacher = root / "teacher.pt"
    save_checkpoint(teacher, DenoiserUNet(cfg.model), cfg, {})
    return teacher, data


def tiny_run(root: Path, teacher: Path, data: Path, steps: int) -> DistillConfig:
    return DistillConfig(
        teacher=str(teacher),
        data_config=str(data),
        base_channels=4,
        time_dim=8,
        steps=steps,
        batch=4,
        ckpt_every=2,
        out=str(root / "student.pt"),
        run_dir=str(root / "run"),
    )


@pytest.fixture
def _keep_threads():
    threads = torch.get_num_threads()  # distill() sets the thread count for the process
    yield
    torch.set_num_threads(threads)


def test_distill_loss_is_zero_for_the_teacher_itself():
    torch.manual_seed(0)
    net = DenoiserUNet(ModelConfig(tile=32, base_channels=8, time_dim=16)).eval()
    state = random_context((32, 32), seed=1).state[None].repeat(3, 0)
    gen = torch.Generator().manual_seed(0)
    assert abs(float(distill_loss(net, net, state, 0.1, gen).detach())) < 1e-5
    other = DenoiserUNet(ModelConfig(tile=32, base_channels=4, time_dim=8))
    assert float(distill_loss(other, net, state, 0.1, gen).detach()) > 1e-3


@pytest.mark.usefixtures("_keep_threads")
def test_distill_writes_a_one_step_student_and_resumes(tmp_path):
    teacher, data = tiny_teacher(tmp_path)
    first = distill(tiny_run(tmp_path, teacher, data, steps=2), progress=False)
    assert first.steps == 2 and len(first.losses) == 1
    second = distill(tiny_run(tmp_path, teacher, data, steps=4), resume=True, progress=False)
    assert second.steps == 4 and second.losses[:1] == first.losses and len(second.losses) == 2
    assert all(np.isfinite(second.losses)) and 0.0 <= second.val["same_07"] <= 1.0
    student = DiffusionPredictor.load(tmp_path / "student.pt", device=CPU)
    assert student.sampler_cfg.steps == 1 and student.model_cfg.base_channels == 4
    out = student.predict(random_context((40, 40), seed=2), k=2, rng=np.random.default_rng(0))
    assert out.prob.shape == (40, 40) and out.samples.shape == (2, 40, 40)


def test_distill_refuses_to_overwrite_its_teacher_and_to_resume_nothing(tmp_path):
    teacher, data = tiny_teacher(tmp_path)
    cfg = dataclasses.replace(tiny_run(tmp_path, teacher, data, steps=2), out=str(teacher))
    with pytest.raises(ConfigError, match="would replace the teacher"):
        distill(cfg, progress=False)
    with pytest.raises(CheckpointError, match="without --resume"):
        distill(tiny_run(tmp_path, teacher, data, steps=2), resume=True, progress=False)

"""Every model and world scene compiles and steps 1 s with motor noise and no MuJoCo warning;
the drone's contact bookkeeping (obstacles, floor after take-off) is right. About 1 s in all."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from cgsim.control.reference import step_reference  # noqa: E402
from cgsim.control.se3 import Se3Controller  # noqa: E402
from cgsim.sim import constants as C  # noqa: E402
from cgsim.sim.drone import DroneSim, vehicle_params_from_model  # noqa: E402
from cgsim.sim.scene import build_model  # noqa: E402
from cgsim.types import VehicleParams  # noqa: E402
from cgsim.world import presets  # noqa: E402
from cgsim.world.grid import OccupancyMap  # noqa: E402
from cgsim.world.spec import World  # noqa: E402

NOISE_N = 0.002


def warnings_of(data) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number
    }


def hover_1s(model, start_w: np.ndarray) -> DroneSim:
    """Closed-loop hover for 1 s at ``start_w`` with motor noise; returns the sim."""
    sim = DroneSim(model, seed=0, motor_noise_std_n=NOISE_N)
    ctl = Se3Controller(sim.params)
    ref = step_reference(start_w, np.zeros(3))
    sim.reset(start_w)
    out = np.zeros(4)
    for _ in range(int(round(1.0 / model.opt.timestep))):
        ctl.motor_thrusts(sim.state_view(), ref.sample(sim.time_s), out)
        sim.step(out)
        assert not sim.in_collision()
    return sim


@pytest.mark.parametrize("path", [C.DRONE_XML, C.SCENE_XML], ids=lambda p: p.name)
def test_model_files_compile_and_step_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.opt.timestep == pytest.approx(C.TIMESTEP_S)
    sim = hover_1s(model, np.array([0.0, 0.0, 1.0]))
    assert warnings_of(sim.data) == {}
    assert np.linalg.norm(sim.state().pos_w - [0, 0, 1]) <= 0.02  # measured 0.002 m


def test_model_matches_published_parameters():
    model = build_model()
    assert vehicle_params_from_model(model) == VehicleParams.crazyflie()
    p = VehicleParams.crazyflie()
    assert p.thrust_to_weight == pytest.approx(1.699, abs=1e-3)  # 4 * 0.1125 / (0.027 * 9.81)
    # the collision hull covers the rotor discs (rotor centre 0.0325 + prop radius 0.0225)
    hull = model.geom(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hull"))
    assert hull.size[0] >= 0.055 and hull.size[1] >= 0.055
    assert hull.contype[0] == 1 and hull.conaffinity[0] == 1 and hull.group[0] == 3


def test_hover_keyframe_is_in_equilibrium():
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe(C.HOVER_KEYFRAME).id)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert np.abs(data.qpos[:3] - [0, 0, 1]).max() <= 1e-6  # measured 0 (exact balance)
    assert warnings_of(data) == {}


def test_rotor_reaction_torques_spin_the_body():
    """Raising M2/M4 (counter-clockwise reaction) must yaw the body positive, nothing else."""
    model = build_model()
    sim = DroneSim(model)
    sim.reset(np.array([0.0, 0.0, 1.0]))
    h = sim.params.hover_thrust_n
    cmd = np.array([h - 0.01, h + 0.01, h - 0.01, h + 0.01])
    for _ in range(100):
        sim.step(cmd)
    w = sim.state().angvel_b
    assert w[2] > 0.5  # measured 1.23 rad/s after 0.2 s
    assert np.abs(w[:2]).max() <= 1e-6


def tiny_world() -> World:
    """4 m x 4 m, one 0.4 m x 0.4 m pillar centred at (2.0, 2.0)."""
    occ = np.zeros((40, 40), bool)
    occ[18:22, 18:22] = True
    return World("pillar", OccupancyMap(occ, 0.1), start_xy=(1.0, 2.0), goal_xy=(3.0, 2.0))


def test_world_scene_compiles_steps_and_starts_at_world_start():
    world = tiny_world()
    model = build_model(world)
    assert np.allclose(model.body(C.DRONE_BODY).pos, world.start_w)
    ground = build_model(world, on_ground=True)
    assert ground.body(C.DRONE_BODY).pos[2] == pytest.approx(0.0111, abs=1e-4)
    sim = hover_1s(model, world.start_w)
    assert warnings_of(sim.data) == {}
    assert len(sim.obstacle_geoms) == 5  # pillar + 4 boundary walls


def test_flying_into_an_obstacle_is_a_collision():
    world = tiny_world()
    sim = DroneSim(build_model(world))
    ctl = Se3Controller(sim.params)
    sim.reset(np.array([1.4, 2.0, 1.0]))
    ref = step_reference(sim.state().pos_w, np.array([1.2, 0.0, 0.0]))  # target inside pillar
    out = np.zeros(4)
    hit_at = None
    for _ in range(1500):
        ctl.motor_thrusts(sim.state_view(), ref.sample(sim.time_s), out)
        sim.step(out)
        if sim.in_collision():
            hit_at = sim.state().pos_w[0]
            break
    assert hit_at is not None
    # pillar face at x = 1.8 m, hull half-width 0.056 m: contact when x reaches ~1.744
    assert hit_at == pytest.approx(1.744, abs=0.02)  # measured 1.747 m


def test_floor_counts_only_after_take_off():
    sim = DroneSim(build_model())
    sim.reset(np.array([0.0, 0.0, 1.0]), on_ground=True)
    for _ in range(250):  # sitting on the floor, motors off: touching, not a collision
        sim.step(np.zeros(4))
        assert not sim.in_collision()
    assert sim.data.ncon > 0 and not sim.airborne
    sim.reset(np.array([0.0, 0.0, 0.3]))  # in the air, motors off: falls and hits the floor
    hit = False
    for _ in range(500):
        sim.step(np.zeros(4))
        hit |= sim.in_collision()
    assert hit


def test_min_clearance_to_pillar():
    world = tiny_world()
    sim = DroneSim(build_model(world))
    sim.reset(np.array([1.0, 2.0, 1.0]))
    # pillar face at x = 1.8, hull reaches x = 1.056
    assert sim.min_clearance_m() == pytest.approx(0.744, abs=1e-3)


def test_every_world_preset_compiles_and_hovers():
    from cgsim.errors import CgsimError
    from cgsim.paths import shared_maps_dir

    names = [p.name for p in presets.list_presets()]
    assert names
    missing = []
    for name in names:
        try:
            world = presets.load_world(name)
        except CgsimError as exc:
            if shared_maps_dir().is_dir():
                raise
            missing.append(f"{name}: {exc}")  # a preset on the absent shared benchmark maps
            continue
        sim = hover_1s(build_model(world), world.start_w)
        assert warnings_of(sim.data) == {}, name
    if missing:
        pytest.skip("presets whose map files are absent: " + "; ".join(missing))

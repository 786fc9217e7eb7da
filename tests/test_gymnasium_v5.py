"""Gymnasium's MuJoCo v5 conventions, ported from Gymnasium's own tests to our environments.

From ``tests/envs/mujoco/test_mujoco_v5.py``, ``test_mujoco_custom_env.py`` and
``test_mujoco_rendering.py`` of Gymnasium (the parts that apply to an env outside Gymnasium),
plus the generic ones every registered env must pass: spec round-trip, pickling, vectorised
creation, ``TimeAwareObservation``.
"""

from __future__ import annotations

import copy
import itertools
import pickle
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils.env_checker import check_env

import crawler_env
from crawler_env import ENV_ID, HOLD_ENV_ID, LOCOMOTION_ENV_ID
from crawler_env.envs import ENVS, env_class
from crawler_env.model import consts

IDS = [env_id for env_id in ENVS if issubclass(env_class(env_id), MujocoEnv)]
"""The MuJoCo envs; the stage env (a step is one primitive of the gait block, not a physics
step) has its own contract tests in ``tests/test_stage_env.py``."""
ROOT = Path(__file__).resolve().parents[1]
# Gymnasium's own MuJoCo tests accept this remark: the observation Box is unbounded.
CHECK_ENV_IGNORE = ("infinity",)


def _flat(env: gym.Env, obs) -> np.ndarray:
    """The observation as one vector (a goal env's ``Dict`` flattened in its key order)."""
    return gym.spaces.flatten(env.observation_space, obs)


def _check_env_quietly(env: gym.Env) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    remarks = [
        str(w.message) for w in caught if not any(ok in str(w.message) for ok in CHECK_ENV_IGNORE)
    ]
    assert not remarks, remarks


@pytest.mark.slow
@pytest.mark.parametrize("env_id", IDS)
def test_spec_has_max_episode_steps_and_the_time_limit_truncates(env_id):
    env = gym.make(env_id)
    steps = env.spec.max_episode_steps
    assert steps == env_class(env_id).time_limit_steps(**env.spec.kwargs) == ENVS[env_id][1]
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, np.float32)
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(zero)
        assert not terminated
        assert truncated == (k == steps - 1)


def test_the_env_never_truncates_itself():
    """Without the TimeLimit (the bare class) nothing ends the episode at T + settle."""
    env = crawler_env.envs.reconfigure.CrawlerReconfigureEnv(
        maneuver_time_s=0.04, settle_time_s=0.0
    )
    env.reset(seed=0)
    for _ in range(5):
        *_, terminated, truncated, _ = env.step(np.zeros(5, np.float32))
        assert not truncated and not terminated


def test_make_sets_the_time_limit_from_the_task_arguments():
    assert crawler_env.make(ENV_ID, maneuver_time_s=4.0).spec.max_episode_steps == 300
    assert crawler_env.make(ENV_ID, frame_skip=5).spec.max_episode_steps == 1000
    assert crawler_env.make(HOLD_ENV_ID, hold_time_s=1.0).spec.max_episode_steps == 50
    assert crawler_env.make(ENV_ID, max_episode_steps=7).spec.max_episode_steps == 7
    # the time step is the model's (RobotParams.timestep_s, which the builder writes)
    params = crawler_env.RobotParams(timestep_s=0.001)
    env = crawler_env.make(LOCOMOTION_ENV_ID, robot_params=params, episode_time_s=2.0)
    assert env.unwrapped.model.opt.timestep == 0.001
    assert env.spec.max_episode_steps == round(2.0 / env.unwrapped.dt) == 200


def test_time_aware_observation_reads_the_time_limit():
    env = gym.wrappers.TimeAwareObservation(gym.make(ENV_ID), normalize_time=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (crawler_env.envs.reconfigure.OBS_SIZE + 1,) and obs[-1] == 0.0
    for _ in range(10):
        obs, *_ = env.step(np.zeros(5, np.float32))
    assert obs[-1] == pytest.approx(10 / 500)


@pytest.mark.parametrize("env_id", IDS)
def test_reset_info_is_not_empty(env_id):
    _, info = gym.make(env_id).reset(seed=0)
    assert len(info) > 0


@pytest.mark.parametrize("env_id", IDS)
def test_reset_state_is_exact_without_noise_and_seeded_with_it(env_id):
    env = gym.make(env_id, reset_noise_scale=0.0)
    obs_a, _ = env.reset(seed=3)
    state_a = (env.unwrapped.data.qpos.copy(), env.unwrapped.data.qvel.copy())
    env.step(np.ones(env.action_space.shape, np.float32))
    obs_b, _ = env.reset(seed=3)
    assert np.array_equal(_flat(env, obs_a), _flat(env, obs_b))
    assert np.array_equal(env.unwrapped.data.qpos, state_a[0])
    assert not env.unwrapped.data.qvel.any()
    noisy = gym.make(env_id, reset_noise_scale=0.1)
    noisy.reset(seed=3)
    qvel = noisy.unwrapped.data.qvel.copy()
    driven = noisy.unwrapped.idx.driven_dof
    assert np.all(qvel[driven] != 0) and np.all(np.abs(qvel[driven]) <= 0.1)
    noisy.reset(seed=3)
    assert np.array_equal(noisy.unwrapped.data.qvel, qvel)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("frame_skip", [1, 2, 3, 4, 5])
def test_frame_skip_passes_check_env_and_sets_dt(env_id, frame_skip):
    env = gym.make(env_id, frame_skip=frame_skip)
    assert env.unwrapped.dt == pytest.approx(0.002 * frame_skip)
    _check_env_quietly(env.unwrapped)


def test_dt_follows_the_model_timestep():
    a = gym.make(ENV_ID)
    b = gym.make(ENV_ID, frame_skip=1)
    b.unwrapped.model.opt.timestep = 0.02
    assert a.unwrapped.dt == b.unwrapped.dt


@pytest.mark.parametrize("env_id", IDS)
def test_set_state_sets_qpos_and_qvel(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    qpos = env.data.qpos + 0.001
    qvel = np.full(env.model.nv, 0.01)
    env.set_state(qpos, qvel)
    assert np.array_equal(env.data.qpos, qpos) and np.array_equal(env.data.qvel, qvel)


def test_model_object_count():
    env = gym.make(ENV_ID).unwrapped
    assert isinstance(env, MujocoEnv)
    m = env.model
    # 21 geoms: the floor, 4 supports and their 4 visual pads, 6 link elements and the 6
    # links' collision capsules (for the walls of a scene)
    assert (m.nq, m.nv, m.nu, m.nbody, m.njnt, m.ngeom, m.ncam, m.nlight) == (
        13,
        13,
        5,
        11,
        13,
        21,
        1,
        1,
    )


@pytest.mark.parametrize("env_id", IDS)
def test_observation_structure_partitions_the_observation(env_id):
    """The named slices cover the observation vector (a goal env's ``obs["observation"]``)."""
    env = gym.make(env_id).unwrapped
    space = env.observation_space
    if isinstance(space, gym.spaces.Dict):
        assert set(space) == {"observation", "achieved_goal", "desired_goal"}
        space = space["observation"]
    slices = sorted(env.observation_structure.values(), key=lambda s: s.start)
    assert slices[0].start == 0 and slices[-1].stop == space.shape[0]
    for a, b in itertools.pairwise(slices):
        assert a.stop == b.start


@pytest.mark.parametrize("env_id", IDS)
def test_reward_is_the_sum_of_its_terms(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    terms = env.unwrapped.reward_terms
    for _ in range(50):
        _, reward, *_, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(sum(info[f"reward_{t}"] for t in terms), abs=1e-12)


# --- rendering --------------------------------------------------------------------------------


def test_metadata_render_modes():
    for env_id in IDS:
        assert gym.make(env_id).metadata["render_modes"] == [
            "human",
            "rgb_array",
            "depth_array",
            "rgbd_tuple",
        ]


@pytest.mark.slow
def test_rgbd_tuple_is_rgb_and_depth():
    rgb_a, depth_a = _render(ENV_ID, "rgbd_tuple")
    rgb_b = _render(ENV_ID, "rgb_array")
    depth_c = _render(ENV_ID, "depth_array")
    assert rgb_a.dtype == np.uint8 and rgb_a.shape == (48, 64, 3)
    assert depth_a.dtype == np.float32 and depth_a.shape == (48, 64)
    assert np.array_equal(rgb_a, rgb_b) and np.array_equal(depth_a, depth_c)


def _render(env_id: str, mode: str, **kwargs):
    env = gym.make(env_id, render_mode=mode, width=64, height=48, **kwargs)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    return frame


@pytest.mark.slow
def test_camera_id_0_is_the_tracking_camera():
    a = _render(ENV_ID, "rgb_array", camera_id=0)
    b = _render(ENV_ID, "rgb_array", camera_id=0)
    c = _render(ENV_ID, "rgb_array", camera_id=-1)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.array_equal(a, _render(ENV_ID, "rgb_array", camera_name="track"))


def test_the_tracking_camera_follows_the_robot():
    """The whole robot stays in view of camera 0 when it is moved away from the origin."""
    env = gym.make(ENV_ID, render_mode="rgb_array", width=200, height=200, camera_id=0)
    env.reset(seed=0)
    u = env.unwrapped
    near = env.render().copy()
    u.data.qpos[u.idx.root_qpos[:2]] = (3.0, -2.0)
    mujoco.mj_forward(u.model, u.data)
    far = env.render()
    red = [((f[..., 0] > 150) & (f[..., 1] < 90) & (f[..., 2] < 90)).sum() for f in (near, far)]
    assert red[0] > 3 and red[1] > 3  # the red fixed supports are visible both times
    env.close()


@pytest.mark.parametrize("size", [(10, 10), (100, 200), (480, 480)])
def test_render_sizes(size):
    width, height = size
    env = gym.make(ENV_ID, render_mode="rgb_array", width=width, height=height)
    env.reset(seed=0)
    assert env.render().shape == (height, width, 3)
    env.close()


@pytest.mark.parametrize("max_geom", [10, 1000])
def test_max_geom_reaches_the_renderer(max_geom):
    env = gym.make(ENV_ID, render_mode="rgb_array", width=32, height=32, max_geom=max_geom)
    assert env.unwrapped.mujoco_renderer.max_geom == max_geom
    env.close()


def test_visual_options_and_default_camera_config_are_accepted():
    options = {mujoco.mjtVisFlag.mjVIS_CONTACTPOINT: True}
    config = {"distance": 2.0, "elevation": -90.0}
    env = gym.make(
        ENV_ID,
        render_mode="rgb_array",
        width=32,
        height=32,
        visual_options=options,
        default_camera_config=config,
    )
    env.reset(seed=0)
    assert env.render().shape == (32, 32, 3)
    assert env.unwrapped.mujoco_renderer.default_cam_config == config
    env.close()


# --- kwargs, spec, pickling, vector envs ------------------------------------------------------


def test_xml_file_takes_a_path_or_a_scene_name(tmp_path):
    by_name = gym.make(ENV_ID, xml_file="scene.xml").unwrapped
    by_path = gym.make(ENV_ID, xml_file=str(consts.SCENE_XML)).unwrapped
    assert by_name.model.nq == by_path.model.nq == 13
    with pytest.raises(FileNotFoundError, match=r"nope\.xml"):
        gym.make(ENV_ID, xml_file="nope.xml")
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><geom type='sphere'/></worldbody>")
    with pytest.raises(ValueError, match="does not compile"):
        gym.make(ENV_ID, xml_file=str(broken))


@pytest.mark.parametrize("env_id", IDS)
def test_spec_round_trip(env_id):
    env = gym.make(env_id)
    spec = EnvSpec.from_json(env.spec.to_json())
    assert spec == env.spec
    again = gym.make(spec)
    assert again.spec.max_episode_steps == env.spec.max_episode_steps
    a, _ = env.reset(seed=5)
    b, _ = again.reset(seed=5)
    assert np.array_equal(_flat(env, a), _flat(env, b))


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_and_deepcopy_give_the_same_env(env_id):
    env = gym.make(env_id, frame_skip=5)
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        a, _ = env.reset(seed=1)
        b, _ = clone.reset(seed=1)
        assert np.array_equal(_flat(env, a), _flat(env, b))
        action = np.full(env.action_space.shape, 0.3, np.float32)
        after = (_flat(env, env.step(action)[0]), _flat(env, clone.step(action)[0]))
        assert np.array_equal(*after)
        assert clone.unwrapped.frame_skip == 5


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_with_the_plain_id(mode):
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode)
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, crawler_env.envs.reconfigure.OBS_SIZE)
        obs, reward, *_ = envs.step(np.zeros((2, 5), np.float32))
        assert np.all(np.isfinite(obs)) and reward.shape == (2,)
    finally:
        envs.close()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("env_id", "start_method"),
    [("CrawlerReconfigure-v1", "forkserver"), ("crawler_env:CrawlerReconfigure-v1", "spawn")],
)
def test_subproc_vec_env_workers_know_the_ids(env_id, start_method):
    """SB3's SubprocVecEnv from a fresh interpreter (no __main__ module to re-import)."""
    code = (
        "import crawler_env\n"
        "from stable_baselines3.common.env_util import make_vec_env\n"
        "from stable_baselines3.common.vec_env import SubprocVecEnv\n"
        f"v = make_vec_env({env_id!r}, n_envs=2, vec_env_cls=SubprocVecEnv,\n"
        f"                 vec_env_kwargs={{'start_method': {start_method!r}}})\n"
        "print(v.reset().shape); v.close()\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=180, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("(2, 38)")


# --- errors -------------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", IDS)
def test_step_before_reset_is_a_clear_error(env_id):
    env = env_class(env_id)()
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(env.action_space.shape, np.float32))


def test_a_diverged_step_has_the_keys_of_every_other_step():
    absurd = crawler_env.RobotParams(
        slide_kp_n_per_m=1e9, slide_kv_ns_per_m=1e-3, slide_force_limit_n=1e9, timestep_s=0.01
    )
    normal = gym.make(ENV_ID)
    normal.reset(seed=0)
    keys = set(normal.step(np.zeros(5, np.float32))[-1])
    env = gym.make(ENV_ID, robot_params=absurd)
    env.reset(seed=0)
    for k in range(50):
        *_, terminated, _, info = env.step(np.array([1, -1, 1, 0, 0], np.float32) * (-1) ** k)
        if terminated:
            break
    assert info["sim_unstable"] and set(info) == keys
    assert info["is_success"] is False
    assert all(info[f"reward_{t}"] == 0.0 for t in env.unwrapped.reward_terms)


@pytest.mark.slow
@pytest.mark.parametrize(("width", "height"), [(480, 480), (400, 300)])
def test_the_default_camera_keeps_every_support_in_frame_at_any_configuration(width, height):
    """Over 40 seeded configurations (any lengths within the drives' strokes, any hinge angle
    within range, anywhere on the floor, any heading), every support's visual pad is seen in
    the default view of render() and of the GIFs, at least 8 px from the border."""
    import mujoco

    from crawler_env.model import physics

    env = crawler_env.make(LOCOMOTION_ENV_ID)
    model, data = env.unwrapped.model, env.unwrapped.data
    cam = physics.camera_from_config(physics.tracking_camera_config(model))
    pads = [model.geom(f"support_O{k}_visual").id for k in range(1, 5)]
    rng = np.random.default_rng(10)
    renderer = mujoco.Renderer(model, height, width)
    try:
        renderer.enable_segmentation_rendering()
        for _ in range(40):
            data.qpos[:] = model.qpos0
            for name in ("slide_1", "slide_2", "slide_3", "hinge_2", "hinge_3"):
                j = model.joint(name)
                data.qpos[j.qposadr[0]] = rng.uniform(*j.range)
            for name, span in (("root_x", 3.0), ("root_y", 3.0), ("root_yaw", np.pi)):
                data.qpos[model.joint(name).qposadr[0]] = rng.uniform(-span, span)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            seg = renderer.render()
            for k, gid in enumerate(pads):
                rows, cols = np.nonzero(
                    (seg[..., 0] == gid) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
                )
                assert rows.size > 0, f"O{k + 1} out of view"
                assert rows.min() >= 8 and cols.min() >= 8, f"O{k + 1} at the border"
                assert rows.max() < height - 8 and cols.max() < width - 8, f"O{k + 1} at the border"
    finally:
        renderer.close()
        env.close()


def test_render_uses_the_tracking_view_by_default():
    from crawler_env.model import physics

    env = gym.make(ENV_ID, render_mode="rgb_array", width=64, height=48)
    try:
        env.reset(seed=0)
        u = env.unwrapped
        assert u.mujoco_renderer.default_cam_config == physics.tracking_camera_config(u.model)
        frame = env.render()
        assert frame.shape == (48, 64, 3) and frame.std() > 0
    finally:
        env.close()


@pytest.mark.parametrize(
    ("env_id", "field", "value"),
    [
        (ENV_ID, "maneuver_time_s", 4.0),
        (HOLD_ENV_ID, "hold_time_s", 1.0),
        (LOCOMOTION_ENV_ID, "episode_time_s", 2.0),
    ],
)
def test_each_task_takes_one_frozen_config_or_its_fields_as_keywords(env_id, field, value):
    import dataclasses
    import pickle

    from crawler_env.envs import env_class

    cls = env_class(env_id)
    config = dataclasses.replace(cls.default_config(), **{field: value})
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.w_slip = 0.0
    by_config = crawler_env.make(env_id, config=config)
    by_keyword = crawler_env.make(env_id, **{field: value})
    try:
        assert by_config.unwrapped.config == by_keyword.unwrapped.config == config
        seconds = sum(getattr(config, name) for name in cls.EPISODE_SECONDS_ARGS)
        assert (
            by_config.spec.max_episode_steps
            == by_keyword.spec.max_episode_steps
            == round(seconds / by_config.unwrapped.dt)
        )
        # a keyword wins over the config's field; the env pickles with its config
        other = crawler_env.make(env_id, config=config, w_slip=7.0)
        assert other.unwrapped.config == dataclasses.replace(config, w_slip=7.0)
        assert pickle.loads(pickle.dumps(other.unwrapped)).config == other.unwrapped.config
        other.close()
    finally:
        by_config.close()
        by_keyword.close()
    with pytest.raises(ValueError, match=rf"{field}=-1.0 is outside the allowed range"):
        dataclasses.replace(config, **{field: -1.0})
    with pytest.raises(ValueError, match="config must be a"):
        crawler_env.make(env_id, config={"w_slip": 1.0})

"""Tests of examples/habitat_peer.py against a stand-in of habitat-lab's ``Env`` interface.

habitat-lab is not installed here. ``FakeHabitatEnv`` implements the part of ``habitat.Env`` the
adapter uses, and computes ``gps`` and ``compass`` with the formulas of habitat-lab's
``EpisodicGPSSensor`` and ``EpisodicCompassSensor`` (quaternions, habitat's axes: x right, y up,
-z forward), so the frame conversion is checked against habitat's own definitions.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
import os
import sys
import threading
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
if HERE not in sys.path:
    sys.path.insert(0, HERE)  # fake_runtime

from trihelper_bridge import PeerCommand, PeerObservation, validate_reply  # noqa: E402
from trihelper_bridge.env import Command, read_observation  # noqa: E402

_HABITAT_BEFORE = "habitat" in sys.modules
_spec = importlib.util.spec_from_file_location("habitat_peer", os.path.join(ROOT, "examples", "habitat_peer.py"))
hp = importlib.util.module_from_spec(_spec)
sys.modules["habitat_peer"] = hp
_spec.loader.exec_module(hp)

try:
    import iceoryx2 as iox
except ImportError:  # pragma: no cover - the package depends on it
    iox = None

HM3D_TASK_IDS = {"chair": 0, "bed": 1, "plant": 2, "toilet": 3, "tv_monitor": 4, "sofa": 5}
ALL_ACTIONS = ("stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down")


# -- quaternions as habitat-lab uses them (w, x, y, z) ---------------------------------------------


def q_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def q_inv(q):
    w, x, y, z = q
    n = w * w + x * x + y * y + z * z
    return (w / n, -x / n, -y / n, -z / n)


def q_rotate(q, v):
    """habitat.utils.geometry_utils.quaternion_rotate_vector."""
    r = q_mul(q_mul(q, (0.0, v[0], v[1], v[2])), q_inv(q))
    return np.array(r[1:], dtype=np.float64)


def q_from_coeff(c):
    """habitat's quaternion_from_coeff: [x, y, z, w] -> quaternion."""
    return (c[3], c[0], c[1], c[2])


def q_yaw(yaw):
    """Rotation by ``yaw`` about habitat's up axis (+y): positive = a left turn."""
    return (math.cos(yaw / 2), 0.0, math.sin(yaw / 2), 0.0)


def habitat_gps(position, start_position, start_rotation, dims=2):
    """habitat-lab EpisodicGPSSensor.get_observation."""
    origin = np.array(start_position, dtype=np.float32)
    p = q_rotate(q_inv(q_from_coeff(start_rotation)), np.asarray(position) - origin)
    if dims == 2:
        return np.array([-p[2], p[0]], dtype=np.float32)
    return p.astype(np.float32)


def habitat_compass(rotation, start_rotation):
    """habitat-lab EpisodicCompassSensor.get_observation (HeadingSensor._quat_to_xy_heading)."""
    q = q_mul(q_inv(rotation), q_from_coeff(start_rotation))
    h = q_rotate(q, np.array([0.0, 0.0, -1.0]))
    phi = math.atan2(h[0], -h[2])  # cartesian_to_polar(-h[2], h[0])[1]
    return np.array([phi], dtype=np.float32)


# -- the stand-in ------------------------------------------------------------------------------------


class FakeEpisode:
    def __init__(self, episode_id, scene_id, object_category, start_position=(0.0, 0.0, 0.0), start_yaw=0.0,
                 goal_position=(0.0, 0.0, -2.0)):
        self.episode_id = episode_id
        self.scene_id = scene_id
        self.object_category = object_category
        self.task_category = object_category  # what objectgoal reports, kept when a test clears object_category
        self.start_position = list(start_position)
        self.start_rotation = [0.0, math.sin(start_yaw / 2), 0.0, math.cos(start_yaw / 2)]
        self.goal_position = np.array(goal_position, dtype=np.float64)


class FakeActionSpace:
    def __init__(self, names):
        self.spaces = {n: None for n in names}


class FakeDataset:
    def __init__(self, episodes, categories):
        self.episodes = episodes
        self.category_to_task_category_id = dict(categories)


class FakeSim:
    previous_step_collided = False


class FakeHabitatEnv:
    """The part of ``habitat.Env`` HabitatPeer uses, with a flat world and habitat's sensors.

    ``walls``: a function of the habitat position that is true where the agent cannot go.
    Observations: ``rgb`` (H, W, 3) uint8 whose pixel (r, c) is ``(step, r % 256, c % 256)``;
    ``depth`` (H, W, 1), normalised 0..1, a ramp over the rows from 0 (top) to 1 (bottom).
    """

    def __init__(self, episodes, *, width=8, height=6, max_episode_steps=500, action_names=ALL_ACTIONS,
                 categories=HM3D_TASK_IDS, gps_dims=2, walls=None, metrics_drop=(), metrics_nan=()):
        self._dataset = FakeDataset(episodes, categories)
        self._task_ids = dict(categories)
        self._iter = iter(episodes)
        self._current = None
        self._from_iter = True
        self.width, self.height = width, height
        self.max_episode_steps = max_episode_steps
        self.action_space = FakeActionSpace(action_names)
        self.gps_dims = gps_dims
        self.walls = walls or (lambda p: False)
        self.metrics_drop = set(metrics_drop)
        self.metrics_nan = set(metrics_nan)
        self.sim = FakeSim()
        self.actions = []  # every action step() got
        self.resets = 0
        self._over = True
        self.closed = False

    # habitat.Env's episode handling
    @property
    def episodes(self):
        return self._dataset.episodes

    @property
    def current_episode(self):
        assert self._current is not None
        return self._current

    @current_episode.setter
    def current_episode(self, ep):
        self._current = ep
        self._from_iter = False

    @property
    def episode_over(self):
        return self._over

    def reset(self):
        if self._from_iter:
            self._current = next(self._iter)
        self._from_iter = True
        ep = self._current
        self.position = np.array(ep.start_position, dtype=np.float64)
        self.rotation = q_from_coeff(ep.start_rotation)
        self.steps = 0
        self.stop_called = False
        self.collisions = 0
        self.is_collision = False
        self._over = False
        self.resets += 1
        return self._obs()

    def step(self, action):
        assert not self._over, "Episode over, call reset before calling step"
        self.actions.append(action)
        name = action["action"] if isinstance(action, dict) else ALL_ACTIONS[int(action)]
        name = name.lower()
        self.is_collision = False
        if name == "stop":
            self.stop_called = True
        elif name == "move_forward":
            p = self.position + q_rotate(self.rotation, np.array([0.0, 0.0, -0.25]))
            if self.walls(p):
                self.is_collision = True
                self.collisions += 1
            else:
                self.position = p
        elif name in ("turn_left", "turn_right"):
            a = math.radians(30.0) * (1 if name == "turn_left" else -1)
            self.rotation = q_mul(self.rotation, q_yaw(a))
        self.sim.previous_step_collided = self.is_collision
        self.steps += 1
        self._over = self.stop_called or self.steps >= self.max_episode_steps
        return self._obs()

    def get_metrics(self):
        dtg = float(np.linalg.norm(self.position - self._current.goal_position))
        success = 1.0 if (self.stop_called and dtg < 1.0) else 0.0
        m = {
            "distance_to_goal": dtg,
            "success": success,
            "spl": 0.8 * success,
            "soft_spl": 0.5 + 0.01 * self.steps,
            "collisions": {"count": self.collisions, "is_collision": self.is_collision},
        }
        for k in self.metrics_drop:
            m.pop(k, None)
        for k in self.metrics_nan:
            m[k] = float("nan")
        return m

    def _obs(self):
        h, w = self.height, self.width
        rgb = np.zeros((h, w, 3), np.uint8)
        rgb[:, :, 0] = self.steps % 256
        rgb[:, :, 1] = (np.arange(h) % 256)[:, None]
        rgb[:, :, 2] = (np.arange(w) % 256)[None, :]
        depth = np.repeat(np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None], w, axis=1)[:, :, None]
        ep = self._current
        return {
            "rgb": rgb,
            "depth": depth,
            "gps": habitat_gps(self.position, ep.start_position, ep.start_rotation, self.gps_dims),
            "compass": habitat_compass(self.rotation, ep.start_rotation),
            "objectgoal": np.array([self._task_ids.get(ep.task_category, 99)]),
        }

    def close(self):
        self.closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def episodes(n=3, category="chair", **kw):
    return [FakeEpisode(str(i), f"hm3d/val/00800-TEEsavR23oF/scene{i}.basis.glb", category, **kw) for i in range(n)]


def command(kind, episode=0, action=None, seq=1, width=8, height=6, max_steps=500):
    kinds = {"reset": 1, "action": 2, "end": 3}
    p = PeerCommand(seq=seq, episode_index=episode, kind=kinds[kind], action=ALL_ACTIONS.index(action) if action else 0,
                    max_steps=max_steps, width=width, height=height, hfov_deg=79.0, camera_height_m=0.88,
                    min_depth_m=0.5, max_depth_m=5.0)
    return Command.from_payload(p)


class PeerCase(unittest.TestCase):
    def make(self, env=None, **kw):
        self.log = io.StringIO()
        env = env if env is not None else FakeHabitatEnv(episodes())
        return env, hp.HabitatPeer(env, prefix="unused_", log=self.log, **kw)

    def run_actions(self, peer, actions, episode=0):
        replies = [peer.handle(command("reset", episode))]
        for i, a in enumerate(actions):
            replies.append(peer.handle(command("action", episode, a, seq=i + 2)))
        return replies


# -- tests -------------------------------------------------------------------------------------------


class ImportTest(unittest.TestCase):
    def test_importable_without_habitat(self):
        if not _HABITAT_BEFORE:
            self.assertNotIn("habitat", sys.modules, "importing habitat_peer must not import habitat")

    def test_main_without_habitat_says_so(self):
        try:
            import habitat  # noqa: F401
        except ImportError:
            pass
        else:  # pragma: no cover
            self.skipTest("habitat-lab is installed here")
        with self.assertRaises(SystemExit) as cm:
            hp.main(["some_config.yaml"])
        self.assertIn("habitat-lab is not installed; see bridges/python/README.md", str(cm.exception.code))


class MainTest(unittest.TestCase):
    """main() with a stand-in ``habitat`` module: config in, settings applied, the loop run."""

    def setUp(self):
        if iox is None:
            self.skipTest("iceoryx2 is not installed")
        self.calls = {}
        calls = self.calls

        class FakeHabitat:
            @staticmethod
            def get_config(path, overrides=None):
                calls["config"] = (path, overrides)
                return {"habitat": {"simulator": {"tilt_angle": 15, "agents": {"main_agent": {"sim_sensors": {
                    "rgb_sensor": {"hfov": 79, "position": [0, 0.88, 0]},
                    "depth_sensor": {"normalize_depth": False, "min_depth": 0.5, "max_depth": 5.0},
                }}}}}}

            @staticmethod
            def Env(config):
                calls["env"] = FakeHabitatEnv(episodes())
                return calls["env"]

        class Recording(hp.HabitatPeer):
            def __init__(self, env, **kw):
                calls["peer"] = kw
                super().__init__(env, **kw)

        self._saved = sys.modules.get("habitat"), hp.HabitatPeer
        sys.modules["habitat"] = FakeHabitat
        hp.HabitatPeer = Recording

    def tearDown(self):
        saved_module, saved_class = self._saved
        if saved_module is None:
            sys.modules.pop("habitat", None)
        else:  # pragma: no cover
            sys.modules["habitat"] = saved_module
        hp.HabitatPeer = saved_class

    def test_main_reads_the_config_and_serves(self):
        prefix = unique_prefix()
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = hp.main(["cfg.yaml", "--override", "habitat.dataset.split=val", "--prefix", prefix,
                          "--timeout", "0.2", "--episode-offset", "1", "--max-depth", "4.5"])
        self.assertIn("stopped (timeout) after 0 episodes", err.getvalue())
        self.assertEqual(rc, 1, "a run that ends on the timeout, not on the agent's end, exits 1")
        self.assertEqual(self.calls["config"], ("cfg.yaml", ["habitat.dataset.split=val"]))
        kw = self.calls["peer"]
        self.assertEqual(kw["prefix"], prefix)
        self.assertEqual((kw["depth_normalized"], kw["min_depth_m"], kw["max_depth_m"]), (False, 0.5, 4.5))
        self.assertEqual((kw["tilt_step_deg"], kw["hfov_deg"], kw["camera_height_m"]), (15.0, 79.0, 0.88))
        self.assertEqual((kw["episode_offset"], kw["far_depth_invalid"], kw["max_tilt_deg"]), (1, True, 90.0))
        self.assertTrue(self.calls["env"].closed, "main closes the habitat env")


class PoseTest(PeerCase):
    def test_gps_compass_to_pose(self):
        self.assertEqual(hp.gps_compass_to_pose([1.0, 2.0], [0.5]), (1.0, -2.0, 0.5))
        self.assertEqual(hp.gps_compass_to_pose(np.array([1.0, 2.0, 3.0]), np.array([-0.25])), (-3.0, -1.0, -0.25))
        with self.assertRaises(hp.EpisodeError):
            hp.gps_compass_to_pose([1.0], [0.0])
        with self.assertRaises(hp.EpisodeError):
            hp.gps_compass_to_pose([float("nan"), 0.0], [0.0])

    def check_moves(self, start_yaw, gps_dims=2):
        start = (3.0, 0.1, -7.0)
        for actions, want in (
            (["move_forward"], (0.25, 0.0, 0.0)),
            (["move_forward", "move_forward"], (0.5, 0.0, 0.0)),
            (["turn_left"] * 3 + ["move_forward"], (0.0, 0.25, math.pi / 2)),
            (["turn_right"] * 3 + ["move_forward"], (0.0, -0.25, -math.pi / 2)),
            (["turn_left", "move_forward"], (0.25 * math.cos(math.pi / 6), 0.25 * math.sin(math.pi / 6), math.pi / 6)),
            (["turn_right"], (0.0, 0.0, -math.pi / 6)),
        ):
            env, peer = self.make(FakeHabitatEnv(episodes(start_position=start, start_yaw=start_yaw), gps_dims=gps_dims))
            r = self.run_actions(peer, actions)[-1]
            for got, exp, what in zip(r["pose"], want, ("x", "y", "yaw")):
                self.assertAlmostEqual(got, exp, places=5, msg=f"{what} after {actions} (start yaw {start_yaw})")

    def test_forward_left_ccw_from_habitat_sensors(self):
        self.check_moves(0.0)

    def test_start_frame_is_relative(self):
        self.check_moves(1.234)
        self.check_moves(-2.5)

    def test_gps_three_dimensional(self):
        self.check_moves(0.7, gps_dims=3)

    def test_reset_pose_is_origin(self):
        _, peer = self.make(FakeHabitatEnv(episodes(start_position=(5, 0, 5), start_yaw=2.0)))
        r = peer.handle(command("reset"))
        for v in r["pose"]:
            self.assertAlmostEqual(v, 0.0, places=6)


class DepthTest(PeerCase):
    def test_normalized(self):
        d = np.array([[0.0, 0.5, 1.0, float("nan")], [0.25, 1e-9, 0.999, -0.1]], np.float32)[:, :, None]
        m = hp.depth_to_metres(d, normalized=True, min_depth_m=0.5, max_depth_m=5.0)
        self.assertEqual(m.shape, (2, 4))
        self.assertEqual(m.dtype, np.float32)
        np.testing.assert_allclose(m, [[0.0, 2.75, 0.0, 0.0], [1.625, 0.0, 0.5 + 0.999 * 4.5, 0.0]], rtol=1e-6)

    def test_normalized_keep_far(self):
        d = np.array([[0.0, 1.0]], np.float32)
        m = hp.depth_to_metres(d, normalized=True, min_depth_m=0.5, max_depth_m=5.0, far_invalid=False)
        np.testing.assert_allclose(m, [[0.0, 5.0]])

    def test_metres(self):
        d = np.array([[0.5, 2.0, 5.0, 0.0], [float("inf"), 4.9, 0.6, 7.0]], np.float32)[:, :, None]
        m = hp.depth_to_metres(d, normalized=False, min_depth_m=0.5, max_depth_m=5.0)
        np.testing.assert_allclose(m, [[0.0, 2.0, 0.0, 0.0], [0.0, 4.9, 0.6, 0.0]], rtol=1e-6)
        m = hp.depth_to_metres(d, normalized=False, min_depth_m=0.5, max_depth_m=5.0, far_invalid=False)
        np.testing.assert_allclose(m, [[0.0, 2.0, 5.0, 0.0], [0.0, 4.9, 0.6, 5.0]], rtol=1e-6)

    def test_bad_shape_and_range(self):
        with self.assertRaises(hp.CameraMismatch):
            hp.depth_to_metres(np.zeros((2, 3, 2), np.float32), normalized=True, min_depth_m=0.5, max_depth_m=5.0)
        with self.assertRaises(ValueError):
            hp.depth_to_metres(np.zeros((2, 3), np.float32), normalized=True, min_depth_m=5.0, max_depth_m=0.5)

    def test_peer_reply_depth(self):
        env = FakeHabitatEnv(episodes(), height=5)
        _, peer = self.make(env)
        r = peer.handle(command("reset", height=5))
        # rows 0, 0.25, 0.5, 0.75, 1.0 normalised over 0.5..5 m; the limits are no reading
        np.testing.assert_allclose(r["depth"][:, 0], [0.0, 1.625, 2.75, 3.875, 0.0], rtol=1e-6)
        env2 = FakeHabitatEnv(episodes(), height=5)
        _, peer2 = self.make(env2, min_depth_m=0.0, max_depth_m=10.0, far_depth_invalid=False)
        r2 = peer2.handle(command("reset", height=5))
        np.testing.assert_allclose(r2["depth"][:, 0], [0.0, 2.5, 5.0, 7.5, 10.0], rtol=1e-6)


class GoalTest(PeerCase):
    def test_object_category_by_name(self):
        for cat, gid in (("chair", 0), ("bed", 1), ("plant", 2), ("toilet", 3), ("tv_monitor", 4), ("sofa", 5)):
            _, peer = self.make(FakeHabitatEnv(episodes(category=cat)))
            self.assertEqual(peer.handle(command("reset"))["goal"], gid, cat)

    def test_objectgoal_through_dataset_categories(self):
        # An episode without object_category: objectgoal's id is looked up in the dataset's
        # category_to_task_category_id (here an MP3D-like order, not the agent's).
        cats = {"chair": 0, "table": 1, "sofa": 2, "bed": 3, "tv_monitor": 4}
        eps = episodes(category="sofa")
        env = FakeHabitatEnv(eps, categories=cats)
        for e in eps:
            e.object_category = None
        _, peer = self.make(env)
        self.assertEqual(peer.handle(command("reset"))["goal"], 5)  # sofa

    def test_objectgoal_default_hm3d_order(self):
        eps = episodes(category="toilet")
        env = FakeHabitatEnv(eps)
        env._dataset.category_to_task_category_id = {}
        for e in eps:
            e.object_category = None
        _, peer = self.make(env)
        self.assertEqual(peer.category_names, dict(enumerate(hp.HM3D_CATEGORIES)))
        self.assertEqual(peer.handle(command("reset"))["goal"], 3)

    def test_unknown_category(self):
        _, peer = self.make(FakeHabitatEnv(episodes(category="table"), categories={"table": 0}))
        with self.assertRaisesRegex(hp.EpisodeError, "'table'.*not one of the agent's goal categories"):
            peer.handle(command("reset"))

    def test_goal_kept_within_episode(self):
        _, peer = self.make(FakeHabitatEnv(episodes(category="bed")))
        for r in self.run_actions(peer, ["move_forward", "turn_left"]):
            self.assertEqual(r["goal"], 1)


class ActionTest(PeerCase):
    def test_names(self):
        env, peer = self.make()
        self.run_actions(peer, ["move_forward", "turn_left", "turn_right", "look_up", "look_down", "stop"])
        self.assertEqual(
            env.actions,
            [{"action": a} for a in ("move_forward", "turn_left", "turn_right", "look_up", "look_down", "stop")],
        )

    def test_upper_case_action_space(self):
        env = FakeHabitatEnv(episodes(), action_names=[a.upper() for a in ALL_ACTIONS])
        _, peer = self.make(env)
        self.assertEqual(peer.action_names["move_forward"], "MOVE_FORWARD")
        self.run_actions(peer, ["move_forward", "stop"])
        self.assertEqual(env.actions, [{"action": "MOVE_FORWARD"}, {"action": "STOP"}])

    def test_missing_action(self):
        env = FakeHabitatEnv(episodes(), action_names=["stop", "move_forward", "turn_left", "turn_right"])
        _, peer = self.make(env)
        self.assertIsNone(peer.action_names["look_up"])
        peer.handle(command("reset"))
        with self.assertRaisesRegex(hp.EpisodeError, "no such action"):
            peer.handle(command("action", 0, "look_up", seq=2))

    def test_action_ids_match_runtime(self):
        self.assertEqual(tuple(hp.ACTIONS), ALL_ACTIONS)
        self.assertEqual(hp.resolve_action_names(None), {a: a for a in ALL_ACTIONS})


class TiltTest(PeerCase):
    def test_tracking(self):
        env, peer = self.make()
        rs = self.run_actions(peer, ["look_down", "look_down", "look_up", "move_forward"])
        self.assertEqual([r["tilt_deg"] for r in rs], [0.0, -30.0, -60.0, -30.0, -30.0])
        r = peer.handle(command("reset", 1, seq=10))
        self.assertEqual(r["tilt_deg"], 0.0)

    def test_step_from_config(self):
        _, peer = self.make(tilt_step_deg=15.0)
        rs = self.run_actions(peer, ["look_up", "look_up"])
        self.assertEqual(rs[-1]["tilt_deg"], 30.0)

    def test_limit(self):
        env, peer = self.make()
        rs = self.run_actions(peer, ["look_up"] * 4 + ["look_down"])
        self.assertEqual([r["tilt_deg"] for r in rs], [0.0, 30.0, 60.0, 90.0, 90.0, 60.0])
        self.assertEqual(len(env.actions), 4, "the look past 90 degrees is not sent to habitat")
        self.assertEqual(peer.looks_refused, 1)
        self.assertIn("not applied", self.log.getvalue())
        self.assertEqual(rs[4]["step"], 4)
        np.testing.assert_array_equal(rs[4]["rgb"], rs[3]["rgb"])


class MetricsTest(PeerCase):
    def test_forwarded_in_every_reply(self):
        env, peer = self.make(FakeHabitatEnv(episodes(goal_position=(0.0, 0.0, -0.5))))
        rs = self.run_actions(peer, ["move_forward", "stop"])
        for r in rs:
            self.assertIsNotNone(r["metrics"])
        self.assertAlmostEqual(rs[0]["metrics"]["dtg"], 0.5)
        self.assertEqual(rs[0]["metrics"]["success"], 0.0)
        last = rs[-1]["metrics"]
        self.assertEqual(last["success"], 1.0)
        self.assertAlmostEqual(last["spl"], 0.8)
        self.assertAlmostEqual(last["soft_spl"], 0.52)
        self.assertAlmostEqual(last["dtg"], 0.25)

    def test_habitat_metrics(self):
        m, why = hp.habitat_metrics({"success": True, "spl": 0.5, "soft_spl": 0.25, "distance_to_goal": 1.5})
        self.assertEqual(m, {"success": 1.0, "spl": 0.5, "soft_spl": 0.25, "dtg": 1.5})
        self.assertIsNone(why)
        m, why = hp.habitat_metrics({"success": 0.0, "spl": 0.0, "distance_to_goal": 1.0})
        self.assertIsNone(m)
        self.assertIn("soft_spl", why)
        m, why = hp.habitat_metrics({"success": 0.0, "spl": float("inf"), "soft_spl": 0.0, "distance_to_goal": 1.0})
        self.assertIsNone(m)
        self.assertIn("spl", why)

    def test_missing_or_nan_metrics_warn_once(self):
        for kw in ({"metrics_drop": ["soft_spl"]}, {"metrics_nan": ["distance_to_goal"]}):
            env = FakeHabitatEnv(episodes(), **kw)
            _, peer = self.make(env)
            rs = self.run_actions(peer, ["move_forward", "move_forward"])
            self.assertTrue(all(r["metrics"] is None for r in rs))
            self.assertEqual(self.log.getvalue().count("carry no metrics"), 1, self.log.getvalue())


class CameraTest(PeerCase):
    def test_size_mismatch(self):
        _, peer = self.make(FakeHabitatEnv(episodes(), width=640, height=480))
        with self.assertRaises(hp.CameraMismatch) as cm:
            peer.handle(command("reset", width=320, height=240))
        msg = str(cm.exception)
        self.assertIn("640x480", msg)
        self.assertIn("320x240", msg)
        self.assertIn("world.width=640", msg)

    def test_size_match(self):
        _, peer = self.make(FakeHabitatEnv(episodes(), width=640, height=480))
        r = peer.handle(command("reset", width=640, height=480))
        self.assertEqual(r["rgb"].shape, (480, 640, 3))
        self.assertEqual(r["depth"].shape, (480, 640))

    def test_fov_and_height_warnings(self):
        _, peer = self.make(hfov_deg=90.0, camera_height_m=1.2, min_depth_m=0.0, max_depth_m=10.0)
        peer.handle(command("reset"))
        peer.handle(command("reset", 1, seq=2))
        log = self.log.getvalue()
        self.assertEqual(log.count("hfov 90.0"), 1)
        self.assertIn("1.2 m high", log)
        self.assertIn("depth range is 0..10 m", log)

    def test_no_warning_when_equal(self):
        _, peer = self.make(hfov_deg=79.0, camera_height_m=0.88)
        peer.handle(command("reset"))
        self.assertEqual(self.log.getvalue(), "")


class EpisodeTest(PeerCase):
    def test_episode_over_is_done(self):
        env, peer = self.make(FakeHabitatEnv(episodes(), max_episode_steps=3))
        rs = self.run_actions(peer, ["move_forward", "turn_left", "move_forward"])
        self.assertEqual([r["done"] for r in rs], [False, False, False, True])
        self.assertEqual([r["step"] for r in rs], [0, 1, 2, 3])

    def test_stop_is_done(self):
        _, peer = self.make()
        rs = self.run_actions(peer, ["move_forward", "stop"])
        self.assertEqual([r["done"] for r in rs], [False, False, True])

    def test_action_after_episode_over(self):
        env, peer = self.make()
        rs = self.run_actions(peer, ["stop", "move_forward"])
        self.assertEqual(len(env.actions), 1, "habitat is not stepped after its episode is over")
        self.assertTrue(rs[-1]["done"])

    def test_collided(self):
        env, peer = self.make(FakeHabitatEnv(episodes(), walls=lambda p: p[2] < -0.3))
        rs = self.run_actions(peer, ["move_forward", "move_forward", "turn_left"])
        self.assertEqual([r["collided"] for r in rs], [False, False, True, False])
        self.assertAlmostEqual(rs[2]["pose"][0], 0.25, places=5)

    def test_episode_ids_and_order(self):
        env, peer = self.make()
        ids = [peer.handle(command("reset", k, seq=k + 1))["episode_id"] for k in range(3)]
        self.assertEqual(ids, ["scene0.basis.glb:0", "scene1.basis.glb:1", "scene2.basis.glb:2"])

    def test_episode_offset(self):
        env, peer = self.make(FakeHabitatEnv(episodes(5)), episode_offset=2)
        self.assertEqual(peer.handle(command("reset", 1, seq=1))["episode_id"], "scene3.basis.glb:3")
        self.assertEqual(peer.handle(command("reset", 0, seq=2))["episode_id"], "scene2.basis.glb:2")
        with self.assertRaisesRegex(hp.EpisodeError, "dataset has 5"):
            peer.handle(command("reset", 3, seq=3))

    def test_long_episode_id_is_cut(self):
        ep = FakeEpisode("e" * 80, "x/" + "\u00e9" * 40 + ".glb", "chair")
        eid = hp.episode_id_of(ep)
        self.assertLessEqual(len(eid.encode("utf-8")), 64)
        self.assertTrue(eid.startswith("\u00e9"))

    def test_orphan_action_ignored(self):
        env, peer = self.make()
        self.assertIsNone(peer.handle(command("action", 4, "move_forward", seq=9)))
        self.assertEqual(peer.commands_ignored, 1)
        self.assertEqual(env.actions, [])

    def test_replies_pass_the_package_checks(self):
        _, peer = self.make()
        cmds = [command("reset")] + [command("action", 0, a, seq=i + 2) for i, a in
                                     enumerate(["move_forward", "look_down", "turn_right", "stop"])]
        for c in cmds:
            validate_reply(c, **peer.handle(c))


class SettingsTest(unittest.TestCase):
    def test_new_config_layout(self):
        cfg = {"habitat": {"simulator": {
            "tilt_angle": 30,
            "agents": {"main_agent": {"sim_sensors": {
                "rgb_sensor": {"width": 640, "height": 480, "hfov": 79, "position": [0, 0.88, 0]},
                "depth_sensor": {"normalize_depth": False, "min_depth": 0.5, "max_depth": 5.0},
            }}},
        }}}
        self.assertEqual(hp.sensor_settings(cfg), {
            "depth_normalized": False, "min_depth_m": 0.5, "max_depth_m": 5.0,
            "hfov_deg": 79.0, "camera_height_m": 0.88, "tilt_step_deg": 30.0,
        })

    def test_old_config_layout(self):
        cfg = {"SIMULATOR": {
            "TILT_ANGLE": 15, "AGENTS": ["AGENT_0"],
            "RGB_SENSOR": {"HFOV": 90, "POSITION": [0, 1.25, 0]},
            "DEPTH_SENSOR": {"NORMALIZE_DEPTH": True, "MIN_DEPTH": 0.0, "MAX_DEPTH": 10.0},
        }}
        self.assertEqual(hp.sensor_settings(cfg), {
            "depth_normalized": True, "min_depth_m": 0.0, "max_depth_m": 10.0,
            "hfov_deg": 90.0, "camera_height_m": 1.25, "tilt_step_deg": 15.0,
        })

    def test_unknown_config(self):
        self.assertEqual(hp.sensor_settings({}), {})

    def test_bad_arguments(self):
        env = FakeHabitatEnv(episodes())
        for kw in ({"max_tilt_deg": 120.0}, {"tilt_step_deg": 0.0}, {"min_depth_m": 3.0, "max_depth_m": 1.0},
                   {"episode_offset": -1}):
            with self.assertRaises(ValueError, msg=str(kw)):
                hp.HabitatPeer(env, **kw)


# -- end to end over iceoryx2 --------------------------------------------------------------------------


import fake_runtime  # noqa: E402
from fake_runtime import FakeRuntime  # noqa: E402


def unique_prefix():
    return fake_runtime.unique_prefix("h")


def tearDownModule():
    fake_runtime.remove_prefixes("h")


@unittest.skipIf(iox is None, "iceoryx2 is not installed")
class EndToEndTest(unittest.TestCase):
    def test_habitat_peer_over_iceoryx2(self):
        prefix = unique_prefix()
        runtime = FakeRuntime(prefix)
        env = FakeHabitatEnv(episodes(2, category="tv_monitor", start_yaw=0.4), max_episode_steps=4)
        log = io.StringIO()
        peer = hp.HabitatPeer(env, prefix=prefix, log=log)
        result = {}

        def serve():
            try:
                result["reason"] = peer.serve(timeout_s=20.0)
            except BaseException as e:  # reported by the test below
                result["error"] = e

        t = threading.Thread(target=serve, daemon=True)
        t.start()
        try:
            runtime.wait_for_peer()
            o = runtime.exchange("reset", 0)
            self.assertEqual((o["seq"], o["episode_index"], o["step"], o["goal"]), (1, 0, 0, 4))
            self.assertEqual((o["width"], o["height"], o["done"], o["collided"], o["has_metrics"]), (8, 6, 0, 0, 1))
            self.assertEqual(o["episode_id"], "scene0.basis.glb:0")
            self.assertEqual((o["x"], o["y"], o["yaw"], o["tilt_deg"]), (0.0, 0.0, 0.0, 0.0))
            self.assertAlmostEqual(o["dtg"], 2.0, places=5)
            self.assertEqual(o["_pad"], 0)
            self.assertEqual(o["_pad2"], 0)
            np.testing.assert_array_equal(o["rgb"][3, 5], [0, 3, 5])
            self.assertEqual(o["depth"][0, 0], 0.0)  # normalised 0: no reading
            self.assertAlmostEqual(float(o["depth"][2, 1]), 0.5 + 0.4 * 4.5, places=5)
            self.assertEqual(o["depth"][5, 7], 0.0)  # normalised 1: the far limit, no reading

            o = runtime.exchange("action", 0, "turn_left")
            self.assertAlmostEqual(o["yaw"], math.pi / 6, places=5)
            o = runtime.exchange("action", 0, "move_forward")
            self.assertAlmostEqual(o["x"], 0.25 * math.cos(math.pi / 6), places=5)
            self.assertAlmostEqual(o["y"], 0.25 * math.sin(math.pi / 6), places=5)
            self.assertEqual(o["step"], 2)
            np.testing.assert_array_equal(o["rgb"][0, 0], [2, 0, 0])
            o = runtime.exchange("action", 0, "look_down")
            self.assertEqual(o["tilt_deg"], -30.0)
            o = runtime.exchange("action", 0, "stop")
            self.assertEqual((o["done"], o["step"], o["success"]), (1, 4, 0.0))

            o = runtime.exchange("reset", 1)
            self.assertEqual((o["episode_index"], o["step"], o["tilt_deg"], o["done"]), (1, 0, 0.0, 0))
            self.assertEqual(o["episode_id"], "scene1.basis.glb:1")
            runtime.send("end")
            t.join(10.0)
            self.assertFalse(t.is_alive(), "the peer did not stop on end")
            if "error" in result:
                raise result["error"]
            self.assertEqual(result["reason"], "end")
            self.assertEqual(peer.episodes_started, 2)
            self.assertIn("stopped (end) after 2 episodes and 6 replies", log.getvalue())
        finally:
            if t.is_alive():
                runtime.send("end")
                t.join(10.0)
            runtime.close()


if __name__ == "__main__":
    unittest.main()

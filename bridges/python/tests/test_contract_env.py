"""Tests of the trihelper_bridge package: the layout checks, the reply checks and a loopback over
iceoryx2 against a fake runtime written in Python (the settings of runtime/src/bridge/external.rs).

``TRIHELPER_BIN=path/to/trihelper`` also checks the mirrors against that binary's
``trihelper contract --json``.
"""

from __future__ import annotations

import copy
import ctypes
import json
import os
import stat
import sys
import tempfile
import textwrap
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

import trihelper_bridge as tb  # noqa: E402
from trihelper_bridge import (  # noqa: E402
    ContractMismatch,
    ExternalEnv,
    PeerCommand,
    PeerObservation,
    check_against_binary,
    check_layouts,
    goal_id,
    load_contract,
    validate_reply,
)
from trihelper_bridge.env import Command, read_observation, write_observation  # noqa: E402

try:
    import iceoryx2 as iox
except ImportError:  # pragma: no cover - the package depends on it
    iox = None

ACTIONS = ("stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down")
KINDS = {"reset": 1, "action": 2, "end": 3}
CMD = "th::PeerCommand.v1"
OBS = "th::PeerObservation.v1"


def command(kind="reset", episode=0, action=None, seq=1, width=8, height=6, max_steps=500):
    return Command.from_payload(PeerCommand(
        seq=seq, episode_index=episode, kind=KINDS[kind], action=ACTIONS.index(action) if action else 0,
        max_steps=max_steps, width=width, height=height, hfov_deg=79.0, camera_height_m=0.88,
        min_depth_m=0.5, max_depth_m=5.0,
    ))


def frame(width=8, height=6, seed=0):
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 5.0, (height, width)).astype(np.float32)
    return rgb, depth


def type_of(contract, name):
    return next(t for t in contract["types"] if t["type_name"] == name)


def field_of(contract, type_name, field):
    return next(f for f in type_of(contract, type_name)["fields"] if f["name"] == field)


# -- layouts ------------------------------------------------------------------------------------------


class LayoutTest(unittest.TestCase):
    def setUp(self):
        self.contract = load_contract()

    def assertMismatch(self, contract, type_name, field):
        with self.assertRaises(ContractMismatch) as cm:
            check_layouts(contract)
        e = cm.exception
        self.assertEqual(e.type_name, type_name, str(e))
        self.assertEqual(e.field, field, str(e))
        self.assertIn(type_name, str(e))
        if field:
            self.assertIn(field, str(e))
        return str(e)

    def test_packaged_contract_passes(self):
        check_layouts(self.contract)
        self.assertEqual(self.contract["contract_version"], tb.CONTRACT_VERSION)
        self.assertEqual(type_of(self.contract, CMD)["size"], ctypes.sizeof(PeerCommand))
        self.assertEqual(type_of(self.contract, OBS)["size"], ctypes.sizeof(PeerObservation))

    def test_sizes_as_documented(self):
        self.assertEqual(ctypes.sizeof(PeerCommand), 48)
        self.assertEqual(ctypes.sizeof(PeerObservation), 2150536)
        self.assertEqual(ctypes.alignment(PeerCommand), 8)
        self.assertEqual(ctypes.alignment(PeerObservation), 8)
        self.assertEqual(PeerObservation.rgb.offset, 136)
        self.assertEqual(PeerObservation.depth.offset, 921736)

    def test_offset_changed(self):
        c = copy.deepcopy(self.contract)
        field_of(c, OBS, "x")["offset"] += 4
        msg = self.assertMismatch(c, OBS, "x")
        self.assertIn("offset 40 in the contract, 36 in ctypes", msg)

    def test_field_renamed(self):
        c = copy.deepcopy(self.contract)
        field_of(c, CMD, "kind")["name"] = "command_kind"
        msg = self.assertMismatch(c, CMD, "command_kind")
        self.assertIn("`kind`", msg)

    def test_field_size_changed(self):
        c = copy.deepcopy(self.contract)
        field_of(c, OBS, "episode_id")["size"] = 32
        self.assertMismatch(c, OBS, "episode_id")

    def test_field_type_changed(self):
        c = copy.deepcopy(self.contract)
        field_of(c, CMD, "max_steps")["ty"] = "i32"
        self.assertMismatch(c, CMD, "max_steps")

    def test_type_size_changed(self):
        c = copy.deepcopy(self.contract)
        type_of(c, OBS)["size"] += 8
        self.assertMismatch(c, OBS, None)

    def test_alignment_changed(self):
        c = copy.deepcopy(self.contract)
        type_of(c, CMD)["align"] = 4
        self.assertMismatch(c, CMD, None)

    def test_version_changed(self):
        c = copy.deepcopy(self.contract)
        c["contract_version"] = 2
        msg = self.assertMismatch(c, "contract", "contract_version")
        self.assertIn("version 2", msg)

    def test_field_added_and_removed(self):
        c = copy.deepcopy(self.contract)
        type_of(c, CMD)["fields"].append({"name": "extra", "offset": 48, "size": 4, "ty": "u32"})
        self.assertMismatch(c, CMD, "extra")
        c = copy.deepcopy(self.contract)
        type_of(c, CMD)["fields"].pop()
        self.assertMismatch(c, CMD, "max_depth_m")

    def test_type_missing_or_renamed(self):
        c = copy.deepcopy(self.contract)
        type_of(c, OBS)["type_name"] = "th::PeerObservation.v2"
        self.assertMismatch(c, OBS, None)

    def test_service_changed(self):
        c = copy.deepcopy(self.contract)
        type_of(c, CMD)["service"] = "peer/commands"
        self.assertMismatch(c, CMD, None)

    def test_actions_and_kinds(self):
        c = copy.deepcopy(self.contract)
        c["actions"] = list(reversed(c["actions"]))
        self.assertMismatch(c, "contract", "actions")
        c = copy.deepcopy(self.contract)
        c["kinds"]["end"] = 4
        self.assertMismatch(c, "contract", "kinds")
        c = copy.deepcopy(self.contract)
        c["max_width"] = 1280
        self.assertMismatch(c, "contract", "max_width")

    def test_load_contract_from_path(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "c.json")
            with open(p, "w", encoding="utf-8") as f:
                json.dump(self.contract, f)
            self.assertEqual(load_contract(p), self.contract)


def fake_binary(directory, body):
    """An executable that behaves as `trihelper contract --json` is told to in ``body`` (Python)."""
    script = os.path.join(directory, "fake_trihelper.py")
    with open(script, "w", encoding="utf-8") as f:
        f.write("import json, sys\n" + textwrap.dedent(body))
    path = os.path.join(directory, "trihelper")
    with open(path, "w", encoding="utf-8") as f:  # a shell wrapper: no limit on the interpreter's path
        f.write(f"#!/bin/sh\nexec '{sys.executable}' '{script}' \"$@\"\n")
    os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR)
    return path


class BinaryTest(unittest.TestCase):
    def test_real_binary(self):
        exe = os.environ.get("TRIHELPER_BIN")
        if not exe:
            self.skipTest("set TRIHELPER_BIN to a trihelper executable to check the mirrors against it")
        contract = check_against_binary(exe)
        self.assertEqual(contract["contract_version"], tb.CONTRACT_VERSION)
        self.assertEqual(contract["types"], load_contract()["types"], "the packaged contract.json is out of date")

    def test_fake_binary_agrees(self):
        text = json.dumps(load_contract())
        with tempfile.TemporaryDirectory() as d:
            exe = fake_binary(d, f"""
                assert sys.argv[1:] == ["contract", "--json"], sys.argv
                print({text!r})
            """)
            self.assertEqual(check_against_binary(exe), load_contract())

    def test_fake_binary_disagrees(self):
        c = load_contract()
        field_of(c, OBS, "depth")["offset"] = 921740
        with tempfile.TemporaryDirectory() as d:
            exe = fake_binary(d, f"print({json.dumps(c)!r})\n")
            with self.assertRaises(ContractMismatch) as cm:
                check_against_binary(exe)
            self.assertEqual((cm.exception.type_name, cm.exception.field), (OBS, "depth"))

    def test_binary_failures(self):
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaisesRegex(RuntimeError, "cannot run"):
                check_against_binary(os.path.join(d, "no_such_trihelper"))
            exe = fake_binary(d, "sys.stderr.write(\"error: unrecognized subcommand 'contract'\\n\"); sys.exit(2)\n")
            with self.assertRaisesRegex(RuntimeError, "exited with 2.*unrecognized subcommand"):
                check_against_binary(exe)
            exe = fake_binary(d, "print('contract v1')\n")
            with self.assertRaisesRegex(RuntimeError, "did not print JSON"):
                check_against_binary(exe)


# -- replies ------------------------------------------------------------------------------------------


class ValidateReplyTest(unittest.TestCase):
    def setUp(self):
        self.cmd = command()
        self.rgb, self.depth = frame()

    def ok(self, **kw):
        args = dict(rgb=self.rgb, depth=self.depth, pose=(0.0, 0.0, 0.0), goal=0)
        args.update(kw)
        return validate_reply(self.cmd, **args)

    def bad(self, pattern, **kw):
        with self.assertRaisesRegex(ValueError, pattern):
            self.ok(**kw)

    def test_good(self):
        r = self.ok(pose=(1, 2.5, np.float32(0.5)), tilt_deg=-30, goal="sofa", done=True, collided=np.bool_(True),
                    metrics={"success": True, "spl": 0.5, "soft_spl": 0.25, "distance_to_goal": 1.5},
                    episode_id="scene:1", step=7)
        self.assertEqual((r.x, r.y, r.yaw, r.tilt_deg, r.goal, r.done, r.collided), (1.0, 2.5, 0.5, -30.0, 5, True, True))
        self.assertEqual(r.metrics, (1.0, 0.5, 0.25, 1.5))
        self.assertEqual((r.episode_id, r.step), (b"scene:1", 7))
        self.assertEqual(self.ok(depth=self.depth[:, :, None]).depth.shape, (6, 8))
        self.ok(depth=self.depth.astype(np.float64))

    def test_rgb(self):
        self.bad("rgb: dtype must be uint8", rgb=self.rgb.astype(np.float32))
        self.bad(r"rgb: shape must be .*\(6, 8, 3\).*got \(8, 6, 3\)", rgb=np.zeros((8, 6, 3), np.uint8))
        self.bad("rgb: shape", rgb=np.zeros((6, 8, 4), np.uint8))
        self.bad("rgb: expected a numpy array", rgb=self.rgb.tolist())

    def test_depth(self):
        self.bad("depth: shape must be", depth=np.zeros((6, 7), np.float32))
        self.bad("depth: shape must be", depth=np.zeros((6, 8, 2), np.float32))
        self.bad("depth: dtype must be floating", depth=np.zeros((6, 8), np.uint16))
        self.bad("depth: expected a numpy array", depth=None)

    def test_pose(self):
        self.bad("pose.x: must be finite", pose=(float("nan"), 0, 0))
        self.bad("pose.y: must be finite", pose=(0, float("inf"), 0))
        self.bad("pose.yaw: must be finite", pose=(0, 0, -float("inf")))
        self.bad("pose: expected", pose=(0, 0))
        self.bad("pose.x: expected a number", pose=("1", 0, 0))

    def test_tilt(self):
        self.ok(tilt_deg=90.0)
        self.ok(tilt_deg=-90.0)
        self.bad(r"tilt_deg: 90.5 is outside \[-90, 90\]", tilt_deg=90.5)
        self.bad("tilt_deg: must be finite", tilt_deg=float("nan"))

    def test_goal(self):
        self.bad("goal: unknown category 'table'", goal="table")
        self.bad("goal: id 6 is not a goal category", goal=6)
        self.bad("goal: expected a category id", goal=1.0)

    def test_flags(self):
        self.bad("done: expected a bool", done=2)
        self.bad("collided: expected a bool", collided="yes")

    def test_metrics(self):
        m = {"success": 0, "spl": 0.0, "soft_spl": 0.0, "dtg": 1.0}
        self.assertEqual(self.ok(metrics=m).metrics, (0.0, 0.0, 0.0, 1.0))
        self.bad("metrics: expected None or a dict", metrics=[0, 0, 0, 0])
        self.bad("metrics.success: missing", metrics={"spl": 0.0, "soft_spl": 0.0, "dtg": 1.0})
        self.bad("metrics.dtg: missing", metrics={"success": 0, "spl": 0.0, "soft_spl": 0.0})
        self.bad("metrics.spl: must be finite", metrics={**m, "spl": float("nan")})
        self.bad("metrics.soft_spl: must be finite", metrics={**m, "soft_spl": float("inf")})
        self.bad("metrics.dtg: must be finite", metrics={**m, "dtg": float("inf")})
        self.bad("metrics.success: expected a bool or 0..1", metrics={**m, "success": 2})

    def test_episode_id(self):
        self.ok(episode_id="e" * 64)
        self.bad("episode_id: 65 bytes of UTF-8, at most 64", episode_id="e" * 65)
        self.bad("episode_id: 66 bytes", episode_id="\u00e9" * 33)
        self.bad("episode_id: must not contain NUL", episode_id="a\0b")
        self.bad("episode_id: expected a str", episode_id=5)

    def test_step(self):
        self.bad("step: expected an int", step=-1)
        self.bad("step: expected an int", step=2**32)

    def test_command(self):
        with self.assertRaisesRegex(ValueError, "cmd: a 'end' command takes no reply"):
            validate_reply(command("end"), rgb=self.rgb, depth=self.depth, pose=(0, 0, 0), goal=0)
        with self.assertRaisesRegex(ValueError, "cmd: camera 641x6 is outside"):
            validate_reply(command(width=641), rgb=self.rgb, depth=self.depth, pose=(0, 0, 0), goal=0)
        with self.assertRaisesRegex(ValueError, "cmd: expected a Command"):
            validate_reply(object(), rgb=self.rgb, depth=self.depth, pose=(0, 0, 0), goal=0)


class GoalIdTest(unittest.TestCase):
    def test_names_and_ids(self):
        for i, name in enumerate(tb.GOAL_CATEGORIES):
            self.assertEqual(goal_id(name), i)
            self.assertEqual(goal_id(i), i)
            self.assertEqual(goal_id(np.int64(i)), i)
        self.assertEqual(tb.GOAL_CATEGORIES, ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa"))

    def test_aliases(self):
        for name, want in (("TV", 4), ("tv monitor", 4), ("tvmonitor", 4), ("Couch", 5), ("potted plant", 2),
                           (" Chair ", 0), ("TOILET", 3)):
            self.assertEqual(goal_id(name), want, name)

    def test_errors(self):
        for bad in ("table", "", -1, 6, True, 2.0, None):
            with self.assertRaises(ValueError, msg=repr(bad)):
                goal_id(bad)


class CodecTest(unittest.TestCase):
    def test_command_from_payload(self):
        c = command("action", episode=3, action="look_down", seq=41, width=640, height=480, max_steps=321)
        self.assertEqual((c.seq, c.episode_index, c.kind, c.action, c.action_id, c.max_steps), (41, 3, "action", "look_down", 5, 321))
        self.assertEqual((c.width, c.height), (640, 480))
        self.assertAlmostEqual(c.camera.hfov_deg, 79.0)
        self.assertAlmostEqual(c.camera.camera_height_m, 0.88, places=6)
        self.assertEqual((c.camera.min_depth_m, c.camera.max_depth_m), (0.5, 5.0))
        r = command("reset")
        self.assertEqual((r.kind, r.action, r.action_id, r.is_reset), ("reset", None, None, True))
        odd = Command.from_payload(PeerCommand(kind=2, action=9))
        self.assertEqual(odd.action, "unknown(9)")
        self.assertEqual(Command.from_payload(PeerCommand(kind=7)).kind, "unknown(7)")

    def test_write_read_roundtrip(self):
        buf = PeerObservation()
        addr = ctypes.addressof(buf)
        ctypes.memset(addr, 0xAB, ctypes.sizeof(PeerObservation))  # stale bytes from an earlier sample
        cmd = command("action", episode=2, action="turn_left", seq=9, width=5, height=4)
        rgb, depth = frame(5, 4, seed=3)
        r = validate_reply(cmd, rgb=rgb, depth=depth, pose=(1.5, -2.0, 0.25), goal="toilet", tilt_deg=-30.0,
                           done=True, collided=True,
                           metrics={"success": 1, "spl": 0.75, "soft_spl": 0.5, "dtg": 0.125},
                           episode_id="scene.glb:17", step=11)
        write_observation(addr, cmd, r)
        o = read_observation(addr)
        self.assertEqual(
            {k: o[k] for k in ("seq", "episode_index", "step", "goal", "done", "collided", "has_metrics", "_pad",
                                "width", "height", "x", "y", "yaw", "tilt_deg", "success", "spl", "soft_spl",
                                "dtg", "_pad2", "episode_id")},
            {"seq": 9, "episode_index": 2, "step": 11, "goal": 3, "done": 1, "collided": 1, "has_metrics": 1,
             "_pad": 0, "width": 5, "height": 4, "x": 1.5, "y": -2.0, "yaw": 0.25, "tilt_deg": -30.0,
             "success": 1.0, "spl": 0.75, "soft_spl": 0.5, "dtg": 0.125, "_pad2": 0, "episode_id": "scene.glb:17"},
        )
        self.assertEqual(bytes(buf.episode_id)[12:], b"\0" * 52, "the episode id is zero-padded")
        np.testing.assert_array_equal(o["rgb"], rgb)
        np.testing.assert_array_equal(o["depth"], depth)
        self.assertFalse(o["rgb"].flags.writeable)
        # no metrics: has_metrics 0 and the metric fields zero
        r2 = validate_reply(cmd, rgb=rgb, depth=depth.astype(np.float64), pose=(0, 0, 0), goal=0)
        write_observation(addr, cmd, r2)
        o2 = read_observation(addr)
        self.assertEqual((o2["has_metrics"], o2["success"], o2["dtg"], o2["episode_id"], o2["step"]), (0, 0.0, 0.0, "", 0))
        np.testing.assert_allclose(o2["depth"], depth, rtol=1e-6)


# -- over iceoryx2 --------------------------------------------------------------------------------------


import fake_runtime  # noqa: E402
from fake_runtime import FakeRuntime  # noqa: E402


def unique_prefix():
    return fake_runtime.unique_prefix("c")


def tearDownModule():
    fake_runtime.remove_prefixes("c")


class PeerThread(threading.Thread):
    """Runs ``body(env)`` with an ExternalEnv on ``prefix`` in its own thread; keeps any error."""

    def __init__(self, prefix, body):
        super().__init__(daemon=True)
        self.prefix, self.body = prefix, body
        self.error = None
        self.env = None
        self.ready = threading.Event()

    def run(self):
        try:
            self.env = ExternalEnv(prefix=self.prefix)
            self.ready.set()
            self.body(self.env)
        except BaseException as e:  # reported by the test
            self.error = e
        finally:
            self.ready.set()

    def finish(self, timeout_s=10.0):
        self.join(timeout_s)
        if self.is_alive():
            raise AssertionError("the peer thread did not finish")
        if self.error is not None:
            raise self.error


@unittest.skipIf(iox is None, "iceoryx2 is not installed")
class LoopbackTest(unittest.TestCase):
    def test_prefix_checked_first(self):
        for bad in ("", "a" * 33, "bad-prefix", "sp ace", "\u00e9t\u00e9"):
            with self.assertRaisesRegex(ValueError, "prefix"):
                ExternalEnv(prefix=bad)

    def test_reset_action_end(self):
        prefix = unique_prefix()
        runtime = FakeRuntime(prefix)
        seen = []
        rgb0, depth0 = frame(8, 6, seed=1)
        rgb1, depth1 = frame(8, 6, seed=2)

        def peer(env):
            for cmd in env.commands(timeout_s=15.0):
                seen.append(cmd)
                if cmd.kind == "reset":
                    env.reply(cmd, rgb=rgb0, depth=depth0[:, :, None], pose=(0.0, 0.0, 0.0), goal="plant",
                              episode_id="house:7",
                              metrics={"success": False, "spl": 0.0, "soft_spl": 0.0, "distance_to_goal": 3.5})
                else:  # goal and step left out: the episode's goal, the steps since the reset
                    env.reply(cmd, rgb=rgb1, depth=depth1, pose=(0.25, -0.5, 0.5), tilt_deg=-30.0,
                              done=cmd.action == "stop", collided=True)

        t = PeerThread(prefix, peer)
        t.start()
        try:
            runtime.wait_for_peer()
            o = runtime.observation(runtime.send("reset", episode=4))
            self.assertEqual(
                {k: o[k] for k in ("seq", "episode_index", "step", "goal", "done", "collided", "has_metrics",
                                    "_pad", "width", "height", "x", "y", "yaw", "tilt_deg", "success", "spl",
                                    "soft_spl", "dtg", "_pad2", "episode_id")},
                {"seq": 1, "episode_index": 4, "step": 0, "goal": 2, "done": 0, "collided": 0, "has_metrics": 1,
                 "_pad": 0, "width": 8, "height": 6, "x": 0.0, "y": 0.0, "yaw": 0.0, "tilt_deg": 0.0,
                 "success": 0.0, "spl": 0.0, "soft_spl": 0.0, "dtg": 3.5, "_pad2": 0, "episode_id": "house:7"},
            )
            np.testing.assert_array_equal(o["rgb"][0, 0], rgb0[0, 0])
            np.testing.assert_array_equal(o["rgb"][5, 7], rgb0[5, 7])
            np.testing.assert_array_equal(o["rgb"], rgb0)
            self.assertEqual(o["depth"][2, 3], depth0[2, 3])
            np.testing.assert_array_equal(o["depth"], depth0)

            o = runtime.observation(runtime.send("action", episode=4, action="move_forward"))
            self.assertEqual((o["seq"], o["episode_index"], o["step"], o["goal"]), (2, 4, 1, 2))
            self.assertEqual((o["x"], o["y"], o["yaw"], o["tilt_deg"]), (0.25, -0.5, 0.5, -30.0))
            self.assertEqual((o["done"], o["collided"], o["has_metrics"], o["dtg"], o["episode_id"]), (0, 1, 0, 0.0, ""))
            np.testing.assert_array_equal(o["rgb"][3, 4], rgb1[3, 4])
            self.assertEqual(o["depth"][1, 6], depth1[1, 6])

            o = runtime.observation(runtime.send("action", episode=4, action="stop"))
            self.assertEqual((o["seq"], o["step"], o["done"]), (3, 2, 1))

            runtime.send("end")
            t.finish()
        finally:
            if t.is_alive():
                runtime.send("end")
                t.join(10.0)
            runtime.close()
        self.assertEqual([(c.seq, c.kind, c.action) for c in seen],
                         [(1, "reset", None), (2, "action", "move_forward"), (3, "action", "stop")])
        self.assertEqual(seen[0].max_steps, 500)
        self.assertEqual((seen[0].width, seen[0].height), (8, 6))
        env = t.env
        self.assertEqual(env.stop_reason, "end")
        self.assertTrue(env.ended)
        self.assertEqual(env.replies, 3)
        self.assertTrue(env.closed, "commands() closes the env when it ends")

    def test_timeout(self):
        prefix = unique_prefix()
        with ExternalEnv(prefix=prefix) as env:
            t0 = time.monotonic()
            self.assertEqual(list(env.commands(timeout_s=0.2, close=False)), [])
            self.assertGreaterEqual(time.monotonic() - t0, 0.2)
            self.assertEqual(env.stop_reason, "timeout")
            self.assertFalse(env.ended)
            self.assertFalse(env.runtime_connected())
            self.assertIsNone(env.recv(timeout_s=0.0))
        self.assertTrue(env.closed)
        with self.assertRaisesRegex(RuntimeError, "closed"):
            env.recv(0.0)

    def test_newest_command_wins_and_reply_checks(self):
        prefix = unique_prefix()
        runtime = FakeRuntime(prefix)
        try:
            with ExternalEnv(prefix=prefix) as env:
                self.assertTrue(env.runtime_connected())
                runtime.wait_for_peer()
                runtime.send("reset", episode=0)
                runtime.send("reset", episode=1)
                cmd = env.recv(timeout_s=5.0)
                self.assertEqual((cmd.seq, cmd.episode_index), (2, 1))
                self.assertEqual(env.skipped_commands, 1)
                rgb, depth = frame()
                with self.assertRaisesRegex(ValueError, "goal: required in the reply to a reset"):
                    env.reply(cmd, rgb=rgb, depth=depth, pose=(0, 0, 0))
                with self.assertRaisesRegex(ValueError, "rgb: shape"):
                    env.reply(cmd, rgb=rgb[:, :4], depth=depth, pose=(0, 0, 0), goal=0)
                self.assertEqual(env.replies, 0, "nothing is sent when a check fails")
                env.reply(cmd, rgb=rgb, depth=depth, pose=(0, 0, 0), goal=0)
                o = runtime.observation(2)
                self.assertEqual((o["seq"], o["episode_index"]), (2, 1))
        finally:
            runtime.close()


if __name__ == "__main__":
    unittest.main()

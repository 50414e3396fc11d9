"""Serve the frames of a recorded run to an agent started with ``--env external``.

    trihelper run --perception coco --episodes 2 --record run.mcap
    python examples/replay_peer.py run.mcap --prefix trihelper_peer_ --actions-out actions.json &
    trihelper run --env external --perception coco --episodes 2

The peer reads the recording's observations (``/th/obs``, ``/camera/rgb``, ``/camera/depth``),
the environment's status (``/th/env_status``: done, collided, the metrics), the episode events
(``/th/episode``: index and id) and the planner's actions (``/th/action``). It answers the reset
of episode ``k`` with the first frame of the recorded episode ``k`` and each action with the next
recorded frame, whatever the action was, and keeps every action it received. With
``--actions-out`` it writes, per episode, the recorded and the received actions (JSON), so the
two runs can be compared step for step: an agent that sees the same frames must choose the same
actions.

A run only needs the ``mcap`` package (``pip install './bridges/python[replay]'``) besides this
package. The recording's binary channels are read with the layouts of
``runtime/src/recording/fields.rs`` (a 16-byte header, then the payload's ``#[repr(C)]`` bytes).
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from trihelper_bridge import ACTIONS, ExternalEnv

# The recording's message header: episode key (u64), step (u32), stage (u8), flags (u8), 2 zero.
_HEADER = struct.Struct("<QIBB2x")
# th::Observation.v1 up to its images: episode, step, goal, t_capture_ns, camera (width, height,
# hfov, camera height, min and max depth), pose (x, y, yaw), tilt_deg.
_OBS = struct.Struct("<QIB3xQIIffffffff")
# th::ipc::EnvStatus.v1: episode, step, episode_index, done, collided, goal, max_steps, then the
# metrics (success, stop_called, steps, spl, soft_spl, dtg, start_dtg, path_length).
_STATUS = struct.Struct("<QIIBBBxIBB2xIfffff")
# th::ActionMsg.v1: episode, step, action, fallback.
_ACTION = struct.Struct("<QIBB")


class RecordingError(ValueError):
    """The file is not a recording this peer can serve (the message says why)."""


@dataclass
class Frame:
    step: int
    goal: int
    width: int
    height: int
    pose: tuple
    tilt_deg: float
    rgb: Optional[np.ndarray] = None
    depth: Optional[np.ndarray] = None
    done: bool = False
    collided: bool = False
    metrics: Optional[dict] = None


@dataclass
class Episode:
    index: int
    key: int
    episode_id: str
    goal: int
    max_steps: int
    frames: Dict[int, Frame] = field(default_factory=dict)
    actions: Dict[int, int] = field(default_factory=dict)

    def recorded_actions(self) -> List[str]:
        """The planner's actions in step order (the action chosen after frame ``t``)."""
        return [ACTIONS[a] if a < len(ACTIONS) else f"unknown({a})" for _, a in sorted(self.actions.items())]


def _raw_image(data: bytes) -> dict:
    """The fields of a ``foxglove.RawImage`` protobuf message (width 2, height 3, encoding 4, data 6)."""
    out, i, n = {}, 0, len(data)

    def varint(i: int):
        shift = v = 0
        while True:
            if i >= n:
                raise RecordingError("a RawImage message ends inside a varint")
            c = data[i]
            i += 1
            v |= (c & 0x7F) << shift
            if c < 0x80:
                return v, i
            shift += 7

    while i < n:
        key, i = varint(i)
        num, wire = key >> 3, key & 7
        if wire == 0:
            _, i = varint(i)
        elif wire == 5:
            out[num] = int.from_bytes(data[i : i + 4], "little")
            i += 4
        elif wire == 1:
            i += 8
        elif wire == 2:
            ln, i = varint(i)
            out[num] = data[i : i + ln]
            i += ln
        else:
            raise RecordingError(f"a RawImage message has wire type {wire}")
    return out


def load_recording(path: str) -> List[Episode]:
    """The recorded episodes, in the order they started, with their frames and actions."""
    try:
        from mcap.reader import make_reader
    except ImportError as e:
        raise RecordingError(f"the replay peer needs the `mcap` package: pip install './bridges/python[replay]' ({e})")
    episodes: Dict[int, Episode] = {}
    order: List[int] = []
    pending: Dict[int, Frame] = {}  # MCAP sequence of an observation -> its frame, until its images came
    statuses: Dict[tuple, tuple] = {}
    try:
        f = open(path, "rb")
    except OSError as e:
        raise RecordingError(f"{path}: cannot open: {e}")
    with f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise RecordingError(f"{path} is not an MCAP recording (trihelper run --record FILE.mcap writes one)")
        f.seek(0)
        frames_by_key: Dict[int, Dict[int, Frame]] = {}
        actions_by_key: Dict[int, Dict[int, int]] = {}
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            topic, data = channel.topic, message.data
            if topic == "/th/episode":
                ev = json.loads(data)
                if ev.get("event") == "start":
                    key = int(ev["episode"])
                    episodes[key] = Episode(
                        index=int(ev["index"]),
                        key=key,
                        episode_id=str(ev.get("episode_id") or ""),
                        goal=int(ev.get("goal", 0)),
                        max_steps=int(ev.get("max_steps", 0)),
                    )
                    order.append(key)
            elif topic == "/th/obs":
                # The payload's own episode key and step: the header of the reset's messages is
                # written before the episode has its key.
                v = _OBS.unpack_from(data, _HEADER.size)
                key, step, goal, _t, w, h, _hfov, _ch, _mind, _maxd, x, y, yaw, tilt = v
                fr = Frame(step=step, goal=goal, width=w, height=h, pose=(x, y, yaw), tilt_deg=tilt)
                frames_by_key.setdefault(key, {})[step] = fr
                pending[message.sequence] = fr
            elif topic in ("/camera/rgb", "/camera/depth"):
                fr = pending.get(message.sequence)
                if fr is None:
                    continue  # an image without its observation (a subsampled log)
                img = _raw_image(data)
                raw = img.get(6, b"")
                if topic == "/camera/rgb":
                    if len(raw) != fr.width * fr.height * 3:
                        raise RecordingError(f"{path}: an rgb frame of step {fr.step} has {len(raw)} bytes")
                    fr.rgb = np.frombuffer(raw, np.uint8).reshape(fr.height, fr.width, 3)
                else:
                    if len(raw) != fr.width * fr.height * 4:
                        raise RecordingError(f"{path}: a depth frame of step {fr.step} has {len(raw)} bytes")
                    fr.depth = np.frombuffer(raw, "<f4").reshape(fr.height, fr.width)
                    pending.pop(message.sequence, None)
            elif topic == "/th/env_status":
                st = _STATUS.unpack_from(data, _HEADER.size)
                statuses[(st[0], st[1])] = st
            elif topic == "/th/action":
                key, step, action, _fallback = _ACTION.unpack_from(data, _HEADER.size)
                actions_by_key.setdefault(key, {})[step] = action
    if not order:
        raise RecordingError(f"{path} holds no episode start (/th/episode); record with `trihelper run --record`")
    for key in order:
        ep = episodes[key]
        ep.frames = frames_by_key.get(key, {})
        ep.actions = actions_by_key.get(key, {})
        for step, fr in ep.frames.items():
            st = statuses.get((key, step))
            if st is not None:
                done, collided = st[3], st[4]
                success, spl, soft_spl, dtg = st[7], st[10], st[11], st[12]
                fr.done, fr.collided = bool(done), bool(collided)
                fr.metrics = {"success": bool(success), "spl": spl, "soft_spl": soft_spl, "dtg": dtg}
        missing = [s for s, fr in ep.frames.items() if fr.rgb is None or fr.depth is None]
        if 0 not in ep.frames or missing:
            raise RecordingError(
                f"{path}: episode {ep.index} ({ep.episode_id}) lacks the images of steps {missing[:5] or [0]}; "
                f"record every stream (no --record-subsample, --record-streams all)"
            )
    return [episodes[k] for k in order]


def serve(env: ExternalEnv, episodes: List[Episode], timeout_s: Optional[float]) -> Dict[int, List[str]]:
    """Answers the runtime's commands from ``episodes``; returns the actions received per episode index."""
    by_index = {ep.index: ep for ep in episodes}
    received: Dict[int, List[str]] = {}
    current: Optional[Episode] = None
    step = 0
    for cmd in env.commands(timeout_s=timeout_s):
        if cmd.kind == "reset":
            current = by_index.get(cmd.episode_index)
            if current is None:
                print(
                    f"replay_peer: the agent asked for episode {cmd.episode_index}; the recording has "
                    f"{sorted(by_index)}; stopping",
                    file=sys.stderr,
                )
                return received
            step = 0
            received[cmd.episode_index] = []
        else:
            if current is None:
                continue  # an action for an episode this peer never started
            received[cmd.episode_index].append(cmd.action)
            step += 1
        fr = current.frames.get(step)
        past_end = fr is None
        if past_end:
            fr = current.frames[max(current.frames)]  # the agent went past the recording: end it
        if (fr.width, fr.height) != (cmd.width, cmd.height):
            print(
                f"replay_peer: the agent's camera is {cmd.width}x{cmd.height}, the recording's {fr.width}x{fr.height}; "
                f"run the agent with the recording's [world] width and height",
                file=sys.stderr,
            )
            return received
        env.reply(
            cmd,
            rgb=fr.rgb,
            depth=fr.depth,
            pose=fr.pose,
            tilt_deg=fr.tilt_deg,
            goal=fr.goal,
            done=fr.done or past_end,
            collided=fr.collided,
            metrics=fr.metrics,
            episode_id=current.episode_id or None,
            step=step,
        )
    return received


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("recording", help="a recording of `trihelper run --record` (every stream)")
    ap.add_argument("--prefix", default="trihelper_peer_", help="iceoryx2 prefix ([runtime.external] prefix)")
    ap.add_argument("--timeout", type=float, default=120.0, help="stop after this many seconds without a command")
    ap.add_argument("--actions-out", help="write the recorded and the received actions per episode (JSON)")
    a = ap.parse_args(argv)
    try:
        episodes = load_recording(a.recording)
    except RecordingError as e:
        print(f"replay_peer: {e}", file=sys.stderr)
        return 2
    n_frames = sum(len(ep.frames) for ep in episodes)
    env = ExternalEnv(prefix=a.prefix)
    print(
        f"replay_peer: {len(episodes)} episodes, {n_frames} frames from {a.recording}; prefix {a.prefix!r}",
        file=sys.stderr,
        flush=True,
    )
    try:
        received = serve(env, episodes, a.timeout)
    except KeyboardInterrupt:
        return 130
    out = {
        "stop_reason": env.stop_reason,
        "replies": env.replies,
        "episodes": [
            {
                "index": ep.index,
                "episode_id": ep.episode_id,
                "recorded": ep.recorded_actions(),
                "received": received.get(ep.index, []),
            }
            for ep in episodes
        ],
    }
    if a.actions_out:
        with open(a.actions_out, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=1)
    print(json.dumps({k: out[k] for k in ("stop_reason", "replies")}))
    return 0 if env.stop_reason == "end" else 1


if __name__ == "__main__":
    sys.exit(main())

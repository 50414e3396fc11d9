"""The peer of ``trihelper bench bridge``: answers every command with one fixed RGB-D frame.

    python examples/bench_peer.py --prefix P

It goes through the package's whole reply path (``ExternalEnv.reply``: the checks, then one copy
of each image into the loaned chunk), so the benchmark times what a Python peer costs the agent
beyond producing its frame. The frame is a gradient (RGB) and a ramp (depth, metres) of the size
each command asks for, made once per size.
"""

import argparse
import math
import sys

import numpy as np

from trihelper_bridge import ExternalEnv


def frame(w: int, h: int):
    u = np.linspace(0, 255, w, dtype=np.float32)[None, :]
    v = np.linspace(0, 255, h, dtype=np.float32)[:, None]
    rgb = np.stack([np.broadcast_to(u, (h, w)), np.broadcast_to(v, (h, w)), np.full((h, w), 96.0)], axis=-1)
    depth = np.broadcast_to(np.linspace(0.5, 4.5, h, dtype=np.float32)[:, None], (h, w))
    return rgb.astype(np.uint8), np.ascontiguousarray(depth)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    frames = {}
    x = y = yaw = 0.0
    with ExternalEnv(prefix=a.prefix) as env:
        for cmd in env.commands(timeout_s=a.timeout):
            if cmd.kind == "reset":
                x = y = yaw = 0.0
            elif cmd.action == "turn_left":
                yaw = math.remainder(yaw + math.radians(30), 2 * math.pi)
            elif cmd.action == "turn_right":
                yaw = math.remainder(yaw - math.radians(30), 2 * math.pi)
            elif cmd.action == "move_forward":
                x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
            key = (cmd.width, cmd.height)
            if key not in frames:
                frames[key] = frame(*key)
            rgb, depth = frames[key]
            env.reply(cmd, rgb=rgb, depth=depth, pose=(x, y, yaw), goal=0)
        print(f"bench_peer: stopped ({env.stop_reason}) after {env.replies} replies", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

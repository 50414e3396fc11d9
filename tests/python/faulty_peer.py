"""An environment peer that misbehaves on purpose, for tests/bridge.rs.

Usage: python faulty_peer.py --prefix P --mode MODE [--after N]

It answers like a well-behaved peer (grey frames, flat depth, dead reckoning) until it has sent
N replies in total, then:

  die        exits at once with status 3, without closing anything (a crashed peer)
  nan_pose   sends one observation whose pose `x` is NaN
  big_width  sends one observation whose `width` is past the contract's 640 pixels
  bad_goal   sends one observation whose `goal` is 99
  wrong_size sends one observation whose size differs from the camera the command asked for

and then goes on answering correctly until the runtime sends "end". The broken fields are
written into the shared-memory chunk directly, past the checks of `ExternalEnv.reply`, as a peer
in another language could.
"""

import argparse
import math
import os
import sys

import numpy as np

from trihelper_bridge import ExternalEnv, PeerObservation
from trihelper_bridge.env import validate_reply, write_observation


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--mode", required=True, choices=["die", "nan_pose", "big_width", "bad_goal", "wrong_size"])
    ap.add_argument("--after", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()

    env = ExternalEnv(prefix=a.prefix)
    x = y = yaw = 0.0
    sent = 0
    broken = False
    for cmd in env.commands(timeout_s=a.timeout):
        if cmd.kind == "reset":
            x = y = yaw = 0.0
        elif cmd.action == "move_forward":
            x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
        elif cmd.action == "turn_left":
            yaw += math.radians(30)
        elif cmd.action == "turn_right":
            yaw -= math.radians(30)
        h, w = cmd.height, cmd.width
        rgb = np.full((h, w, 3), 128, np.uint8)
        depth = np.full((h, w), 2.0, np.float32)
        if sent == a.after and not broken:
            broken = True
            if a.mode == "die":
                print("faulty_peer: dying", file=sys.stderr, flush=True)
                os._exit(3)
            r = validate_reply(cmd, rgb=rgb, depth=depth, pose=(x, y, yaw), goal=0)
            sample = env._publisher.loan_uninit()
            addr = sample.payload_ptr
            write_observation(addr, cmd, r)
            p = PeerObservation.from_address(addr)
            if a.mode == "nan_pose":
                p.x = float("nan")
            elif a.mode == "big_width":
                p.width = 100000
            elif a.mode == "bad_goal":
                p.goal = 99
            elif a.mode == "wrong_size":
                p.width = w // 2
            sample.assume_init().send()
            print(f"faulty_peer: sent a {a.mode} observation", file=sys.stderr, flush=True)
        else:
            env.reply(cmd, rgb=rgb, depth=depth, pose=(x, y, yaw), goal=0)
        sent += 1
    print(f"faulty_peer: stopped ({env.stop_reason}) after {sent} replies", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

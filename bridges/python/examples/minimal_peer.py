"""The smallest environment peer: grey frames, flat depth, odometry by dead reckoning.

    trihelper run --env external --perception coco --episodes 1 \
        --set 'runtime.external.prefix="trihelper_peer_"'
    python examples/minimal_peer.py --prefix trihelper_peer_

Replace the grey frames with your robot's camera and the dead reckoning with its odometry.
"""

import argparse
import math
import sys

import numpy as np

from trihelper_bridge import ExternalEnv


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prefix", default="trihelper_peer_", help="iceoryx2 prefix ([runtime.external] prefix)")
    ap.add_argument("--timeout", type=float, default=None, help="give up after this many seconds without a command")
    ap.add_argument("--goal", type=int, default=0, help="goal category id (0 chair .. 5 sofa)")
    a = ap.parse_args(argv)

    x = y = yaw = tilt = 0.0
    steps = 0
    env = ExternalEnv(prefix=a.prefix)
    print(f"peer up on prefix {a.prefix!r}; waiting for the agent", file=sys.stderr)
    try:
        for cmd in env.commands(timeout_s=a.timeout):
            if cmd.kind == "reset":
                x = y = yaw = tilt = 0.0
                steps = 0
            else:
                steps += 1
                if cmd.action == "move_forward":
                    x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
                elif cmd.action == "turn_left":
                    yaw += math.radians(30)
                elif cmd.action == "turn_right":
                    yaw -= math.radians(30)
                elif cmd.action == "look_up":
                    tilt = min(tilt + 30.0, 90.0)
                elif cmd.action == "look_down":
                    tilt = max(tilt - 30.0, -90.0)
            h, w = cmd.height, cmd.width
            rgb = np.full((h, w, 3), 128, np.uint8)
            depth = np.full((h, w), 2.0, np.float32)
            done = cmd.action == "stop" or steps >= cmd.max_steps
            env.reply(cmd, rgb=rgb, depth=depth, pose=(x, y, yaw), tilt_deg=tilt, goal=a.goal, done=done)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(f"peer stopped ({env.stop_reason}) after {env.replies} replies", file=sys.stderr)
    return 0 if env.stop_reason == "end" else 1


if __name__ == "__main__":
    sys.exit(main())

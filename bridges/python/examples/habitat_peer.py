"""Drive the agent with habitat-lab's ObjectNav episodes (HM3D) as its environment.

    trihelper run --env external --perception coco --episodes 3 \
        --set 'runtime.external.prefix="trihelper_peer_"'
    python examples/habitat_peer.py path/to/objectnav_hm3d.yaml --prefix trihelper_peer_

Each reset of the agent starts the next habitat episode (habitat's own episode order, or with
``--episode-offset K`` the dataset's episode ``K + index``), and each action of the agent is one
``env.step``. The peer sends back habitat's RGB and depth, the pose from habitat's ``gps`` and
``compass`` sensors in the agent's frame, the goal category, ``done`` (habitat's
``episode_over``) and habitat's metrics (``success``, ``spl``, ``soft_spl``,
``distance_to_goal``).

Frames and units (``docs/contract.md``):

* **Pose.** habitat's ``EpisodicGPSSensor`` gives the position in the episode-start frame as
  ``[-z, x]`` of habitat's axes (x right, y up, -z forward), that is ``[forward, right]``; the
  agent wants ``x`` forward and ``y`` left, so ``x = gps[0]`` and ``y = -gps[1]``. With a
  3-dimensional gps (``dimensionality: 3``), ``[x, y, z]`` in the start frame, ``x = -z`` and
  ``y = -x``. habitat's ``EpisodicCompassSensor`` is the heading in radians from the start
  heading, positive when the agent turned left (counter-clockwise seen from above), which is
  already the agent's ``yaw``.
* **Depth.** habitat clips depth to ``[min_depth, max_depth]`` and, unless ``normalize_depth`` is
  false, scales it to 0..1. The peer converts it back to metres. Readings at the near limit
  (closer than ``min_depth``, or no hit) become 0, no reading; so do readings at the far limit
  unless ``far_depth_invalid`` is false, as in the agent's built-in world.
* **Tilt.** Each applied look_up / look_down moves the camera by ``tilt_step_deg`` (habitat's
  ``tilt_angle``, 30 in the ObjectNav configs); the tilt is 0 at each reset. A look that would
  take the camera past ``max_tilt_deg`` (at most 90, what the contract allows) is not sent to
  habitat: the reply repeats the last frame.
* **Goal.** The episode's ``object_category`` (or the name of habitat's ``objectgoal`` id in the
  dataset's ``category_to_task_category_id``) is mapped by name to the agent's goal ids (chair,
  bed, plant, toilet, tv_monitor, sofa). An episode with another category is an error.

This file imports habitat only in :func:`main`; :class:`HabitatPeer` takes any object with
``habitat.Env``'s interface, which is how ``tests/test_habitat_peer.py`` tests it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Any, Dict, Mapping, Optional, Sequence, TextIO, Tuple

import numpy as np

from trihelper_bridge import ACTIONS, DEFAULT_PREFIX, GOAL_CATEGORIES, ExternalEnv, goal_id
from trihelper_bridge.contract import EPISODE_ID_BYTES

__all__ = [
    "CameraMismatch",
    "EpisodeError",
    "HM3D_CATEGORIES",
    "HabitatPeer",
    "depth_to_metres",
    "gps_compass_to_pose",
    "habitat_metrics",
    "main",
    "resolve_action_names",
    "sensor_settings",
]

#: habitat's HM3D ObjectNav task categories, in their ``objectgoal`` id order (also the agent's).
HM3D_CATEGORIES = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")

#: The metrics forwarded to the agent: habitat's measure name -> the reply's key.
_METRICS = (("success", "success"), ("spl", "spl"), ("soft_spl", "soft_spl"), ("distance_to_goal", "dtg"))

# Depth values this close to a limit count as at the limit (habitat clips to the limits exactly).
_DEPTH_EPS_NORMALIZED = 1e-6
_DEPTH_EPS_M = 1e-4


class CameraMismatch(ValueError):
    """habitat's sensors and the agent's camera differ in a way the agent cannot work with."""


class EpisodeError(ValueError):
    """An episode the agent cannot run (unknown goal category, no such episode, missing sensor)."""


# -- pure conversions ----------------------------------------------------------------------------


def gps_compass_to_pose(gps: Any, compass: Any) -> Tuple[float, float, float]:
    """The agent's ``(x, y, yaw)`` (metres forward / left of the start, radians counter-clockwise)
    from habitat's ``gps`` (``[forward, right]``, or ``[x, y, z]`` in the start frame) and
    ``compass`` (radians, counter-clockwise positive)."""
    g = np.asarray(gps, dtype=np.float64).reshape(-1)
    c = np.asarray(compass, dtype=np.float64).reshape(-1)
    if g.size == 2:
        x, y = float(g[0]), -float(g[1])
    elif g.size == 3:
        x, y = -float(g[2]), -float(g[0])
    else:
        raise EpisodeError(f"gps: expected 2 or 3 values, got shape {np.shape(gps)}")
    if c.size != 1:
        raise EpisodeError(f"compass: expected 1 value, got shape {np.shape(compass)}")
    yaw = float(c[0])
    for name, v in (("gps", x), ("gps", y), ("compass", yaw)):
        if not math.isfinite(v):
            raise EpisodeError(f"{name}: habitat gave a non-finite value ({gps!r}, {compass!r})")
    return x, y, yaw


def depth_to_metres(
    depth: Any,
    *,
    normalized: bool,
    min_depth_m: float,
    max_depth_m: float,
    far_invalid: bool = True,
) -> np.ndarray:
    """habitat's depth observation (``(H, W, 1)`` or ``(H, W)``) as metres, ``(H, W)`` float32.

    ``normalized``: habitat's ``normalize_depth`` (values 0..1 over ``[min_depth_m,
    max_depth_m]``); otherwise the values are metres already. Readings at the near limit and
    non-finite ones become 0 (no reading); readings at the far limit too when ``far_invalid``.
    """
    if not (math.isfinite(min_depth_m) and math.isfinite(max_depth_m) and 0.0 <= min_depth_m < max_depth_m):
        raise ValueError(f"depth range: need 0 <= min_depth < max_depth, got {min_depth_m}..{max_depth_m}")
    d = np.asarray(depth)
    if d.ndim == 3 and d.shape[2] == 1:
        d = d[:, :, 0]
    if d.ndim != 2:
        raise CameraMismatch(f"depth: expected shape (H, W, 1) or (H, W), got {d.shape}")
    d = d.astype(np.float32, copy=False)
    finite = np.isfinite(d)
    if normalized:
        lo, hi = _DEPTH_EPS_NORMALIZED, 1.0 - _DEPTH_EPS_NORMALIZED
        near = d <= lo
        far = d >= hi
        m = np.float32(min_depth_m) + d * np.float32(max_depth_m - min_depth_m)
    else:
        near = d <= min_depth_m + _DEPTH_EPS_M
        far = d >= max_depth_m - _DEPTH_EPS_M
        m = d.copy()
    bad = ~finite | near
    if far_invalid:
        bad |= far
    else:
        m = np.where(far & finite, np.float32(max_depth_m), m)
    m = np.where(bad, np.float32(0.0), m)
    return np.ascontiguousarray(m, dtype=np.float32)


def habitat_metrics(metrics: Mapping[str, Any]) -> Tuple[Optional[Dict[str, float]], Optional[str]]:
    """The reply's metrics from habitat's ``get_metrics()``, or ``(None, why)`` when one of
    ``success``, ``spl``, ``soft_spl``, ``distance_to_goal`` is missing or not a finite number."""
    out: Dict[str, float] = {}
    for name, key in _METRICS:
        if name not in metrics or metrics[name] is None:
            return None, f"habitat reports no `{name}` (add it to the task's measurements)"
        v = metrics[name]
        try:
            f = float(v)
        except (TypeError, ValueError):
            return None, f"habitat's `{name}` is not a number: {v!r}"
        if not math.isfinite(f):
            return None, f"habitat's `{name}` is {f}"
        out[key] = f
    out["success"] = 1.0 if out["success"] >= 0.5 else 0.0
    return out, None


def _action_keys(action_space: Any) -> Optional[Sequence[str]]:
    spaces = getattr(action_space, "spaces", None)
    if isinstance(spaces, Mapping):
        return [str(k) for k in spaces.keys()]
    if isinstance(action_space, Mapping):
        return [str(k) for k in action_space.keys()]
    return None


def resolve_action_names(action_space: Any) -> Dict[str, Optional[str]]:
    """habitat's name of each of the agent's actions (``"move_forward"`` -> ``"move_forward"`` or
    ``"MOVE_FORWARD"``), matched case-insensitively against the env's action space; ``None`` for
    an action the task does not have. Without a readable action space, the lower-case names."""
    keys = _action_keys(action_space)
    if keys is None:
        return {a: a for a in ACTIONS}
    by_lower = {k.lower(): k for k in keys}
    return {a: by_lower.get(a) for a in ACTIONS}


def _field(obj: Any, name: str) -> Any:
    """``obj.name`` / ``obj[name]`` in lower or upper case (habitat's old and new configs)."""
    for n in (name, name.upper()):
        try:
            v = getattr(obj, n)
        except Exception:
            v = None
        if v is None:
            try:
                v = obj[n]
            except Exception:
                v = None
        if v is not None:
            return v
    return None


def _path(obj: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if obj is None:
            return None
        obj = _field(obj, part)
    return obj


def sensor_settings(config: Any) -> Dict[str, Any]:
    """What the peer needs from a habitat config: the depth sensor's ``normalize_depth``,
    ``min_depth``, ``max_depth``, the RGB sensor's ``hfov`` and height, and the simulator's
    ``tilt_angle``. Reads habitat-lab 0.2.3+ configs (``habitat.simulator.agents.main_agent
    .sim_sensors``) and the older ``SIMULATOR.DEPTH_SENSOR`` layout; a value it cannot find is
    left out (the peer's defaults, habitat's ObjectNav values, apply)."""
    sims = [_path(config, "habitat.simulator"), _path(config, "simulator")]
    sim = next((s for s in sims if s is not None), None)
    out: Dict[str, Any] = {}
    if sim is None:
        return out
    agent = _path(sim, "agents.main_agent")
    if agent is None:
        agents = _field(sim, "agents")
        try:
            agent = next(iter(agents.values())) if agents is not None else None
        except Exception:
            agent = None
    holders = [_field(agent, "sim_sensors"), sim] if agent is not None else [sim]

    def sensor(kind: str) -> Any:
        for h in holders:
            s = _field(h, kind) if h is not None else None
            if s is not None:
                return s
        return None

    depth = sensor("depth_sensor")
    if depth is not None:
        for key, name in (("depth_normalized", "normalize_depth"), ("min_depth_m", "min_depth"), ("max_depth_m", "max_depth")):
            v = _field(depth, name)
            if v is not None:
                out[key] = bool(v) if key == "depth_normalized" else float(v)
    rgb = sensor("rgb_sensor")
    if rgb is not None:
        hfov = _field(rgb, "hfov")
        if hfov is not None:
            out["hfov_deg"] = float(hfov)
        pos = _field(rgb, "position")
        try:
            out["camera_height_m"] = float(list(pos)[1])
        except Exception:
            pass
    tilt = _field(sim, "tilt_angle")
    if tilt is not None:
        out["tilt_step_deg"] = float(tilt)
    return out


def _episode_name(episode: Any) -> Tuple[str, str]:
    scene = str(getattr(episode, "scene_id", "") or "")
    return os.path.basename(scene), str(getattr(episode, "episode_id", "") or "")


def episode_id_of(episode: Any) -> str:
    """The id the agent gets for a habitat episode, ``SCENE_FILE:EPISODE_ID`` (for example
    ``TEEsavR23oF.basis.glb:12``), cut to the contract's 64 bytes of UTF-8."""
    scene, eid = _episode_name(episode)
    s = f"{scene}:{eid}" if scene else eid
    b = s.encode("utf-8")[:EPISODE_ID_BYTES]
    return b.decode("utf-8", "ignore").replace("\0", "")


# -- the adapter ---------------------------------------------------------------------------------


class HabitatPeer:
    """The agent's environment is a habitat ``Env`` (or anything with its interface).

    ``env``: ``reset()`` -> observations with ``rgb`` (H x W x 3 uint8), ``depth`` (H x W x 1),
    ``gps``, ``compass`` and ``objectgoal``; ``step({"action": name})``; ``episode_over``;
    ``get_metrics()``; ``current_episode`` (``episode_id``, ``scene_id``, ``object_category``);
    optionally ``episodes`` (for ``episode_offset``) and ``action_space``.

    The depth and tilt settings default to habitat's ObjectNav HM3D configs (normalised depth over
    0.5..5 m, ``tilt_angle`` 30); :func:`main` reads them from the habitat config. ``hfov_deg`` and
    ``camera_height_m`` (habitat's camera, when known) are compared with the agent's camera, with a
    warning if they differ. ``category_names``: habitat's ``objectgoal`` id -> category name, used
    when an episode has no ``object_category`` (default: the dataset's
    ``category_to_task_category_id``, else HM3D's order).

    :meth:`handle` turns one command into one reply without any shared memory (the tests use it);
    :meth:`serve` is the loop over the runtime's commands.
    """

    def __init__(
        self,
        env: Any,
        prefix: str = DEFAULT_PREFIX,
        *,
        depth_normalized: bool = True,
        min_depth_m: float = 0.5,
        max_depth_m: float = 5.0,
        far_depth_invalid: bool = True,
        tilt_step_deg: float = 30.0,
        max_tilt_deg: float = 90.0,
        episode_offset: Optional[int] = None,
        category_names: Optional[Mapping[int, str]] = None,
        hfov_deg: Optional[float] = None,
        camera_height_m: Optional[float] = None,
        log: Optional[TextIO] = None,
    ):
        if not (math.isfinite(min_depth_m) and math.isfinite(max_depth_m) and 0.0 <= min_depth_m < max_depth_m):
            raise ValueError(f"depth range: need 0 <= min_depth_m < max_depth_m, got {min_depth_m}..{max_depth_m}")
        if not (math.isfinite(tilt_step_deg) and tilt_step_deg > 0.0):
            raise ValueError(f"tilt_step_deg: must be a positive number of degrees, got {tilt_step_deg}")
        if not (math.isfinite(max_tilt_deg) and 0.0 <= max_tilt_deg <= 90.0):
            raise ValueError(f"max_tilt_deg: must be within 0..90 (the contract's limit), got {max_tilt_deg}")
        if episode_offset is not None and (isinstance(episode_offset, bool) or int(episode_offset) < 0):
            raise ValueError(f"episode_offset: must be None or an index >= 0, got {episode_offset!r}")
        self.env = env
        self.prefix = prefix
        self.depth_normalized = bool(depth_normalized)
        self.min_depth_m = float(min_depth_m)
        self.max_depth_m = float(max_depth_m)
        self.far_depth_invalid = bool(far_depth_invalid)
        self.tilt_step_deg = float(tilt_step_deg)
        self.max_tilt_deg = float(max_tilt_deg)
        self.episode_offset = None if episode_offset is None else int(episode_offset)
        self.hfov_deg = hfov_deg
        self.camera_height_m = camera_height_m
        self.log = log if log is not None else sys.stderr
        self.action_names = resolve_action_names(getattr(env, "action_space", None))
        if category_names is None:
            mapping = getattr(getattr(env, "_dataset", None), "category_to_task_category_id", None)
            if isinstance(mapping, Mapping) and mapping:
                category_names = {int(v): str(k) for k, v in mapping.items()}
            else:
                category_names = dict(enumerate(HM3D_CATEGORIES))
        self.category_names = {int(k): str(v) for k, v in category_names.items()}

        #: The running episode's index, goal id, id, steps, tilt and last observation.
        self.episode_index: Optional[int] = None
        self.goal: Optional[int] = None
        self.episode_id: Optional[str] = None
        self.steps = 0
        self.tilt_deg = 0.0
        self._last_obs: Optional[Mapping[str, Any]] = None
        #: Counts for the closing line.
        self.episodes_started = 0
        self.looks_refused = 0
        self.commands_ignored = 0
        self._warned: set = set()

    # -- helpers ---------------------------------------------------------------------------

    def warn(self, key: str, message: str) -> None:
        """Prints ``message`` once per ``key``."""
        if key in self._warned:
            return
        self._warned.add(key)
        print(f"habitat_peer: warning: {message}", file=self.log, flush=True)

    def check_camera(self, obs: Mapping[str, Any], cmd: Any) -> None:
        """Raises :class:`CameraMismatch` when habitat's images are not the size the agent asked
        for; warns when the field of view, camera height or depth range differ."""
        rgb, depth = obs.get("rgb"), obs.get("depth")
        if rgb is None or depth is None:
            missing = [k for k in ("rgb", "depth") if obs.get(k) is None]
            raise CameraMismatch(
                f"habitat's observations have no {' and no '.join(missing)}: the task needs an RGB and a depth "
                f"sensor (rgb_sensor, depth_sensor in the agent's sim_sensors)"
            )
        rh, rw = np.shape(rgb)[:2]
        dh, dw = np.shape(depth)[:2]
        w, h = cmd.width, cmd.height
        if (rw, rh) != (w, h) or (dw, dh) != (w, h):
            raise CameraMismatch(
                f"habitat's sensors give {rw}x{rh} RGB and {dw}x{dh} depth images but the agent expects {w}x{h}: "
                f"make them equal, either in the agent's config (--set world.width={rw} --set world.height={rh}) or "
                f"in habitat's (rgb_sensor and depth_sensor width={w}, height={h})"
            )
        cam = cmd.camera
        if self.hfov_deg is not None and abs(float(self.hfov_deg) - cam.hfov_deg) > 0.5:
            self.warn(
                "hfov",
                f"habitat's camera has hfov {self.hfov_deg} degrees but the agent assumes {cam.hfov_deg:g} "
                f"(set world.hfov_deg={self.hfov_deg}); its depth projection will be off",
            )
        if self.camera_height_m is not None and abs(float(self.camera_height_m) - cam.camera_height_m) > 0.02:
            self.warn(
                "camera_height",
                f"habitat's camera is {self.camera_height_m} m high but the agent assumes {cam.camera_height_m:g} m "
                f"(set world.camera_height_m={self.camera_height_m})",
            )
        if abs(self.min_depth_m - cam.min_depth_m) > 1e-3 or abs(self.max_depth_m - cam.max_depth_m) > 1e-3:
            self.warn(
                "depth_range",
                f"habitat's depth range is {self.min_depth_m:g}..{self.max_depth_m:g} m but the agent assumes "
                f"{cam.min_depth_m:g}..{cam.max_depth_m:g} m (set world.min_depth_m / world.max_depth_m)",
            )

    def goal_of(self, obs: Mapping[str, Any], episode: Any) -> int:
        """The agent's goal id of the episode: its ``object_category`` or the name of ``objectgoal``."""
        name = getattr(episode, "object_category", None)
        if not name:
            og = obs.get("objectgoal")
            if og is None:
                raise EpisodeError(
                    "the episode has no object_category and habitat's observations no `objectgoal`: "
                    "add the objectgoal_sensor to the task's lab_sensors"
                )
            gid = int(np.asarray(og).reshape(-1)[0])
            name = self.category_names.get(gid)
            if name is None:
                raise EpisodeError(
                    f"objectgoal {gid} is not in the dataset's categories {self.category_names}; pass category_names"
                )
        try:
            return goal_id(str(name))
        except ValueError:
            _, eid = _episode_name(episode)
            raise EpisodeError(
                f"episode {eid!r} looks for {name!r}, which is not one of the agent's goal categories "
                f"{list(GOAL_CATEGORIES)}: use an HM3D ObjectNav dataset, or keep only episodes of those categories"
            ) from None

    def reply_for(self, obs: Mapping[str, Any], *, collided: bool = False) -> Dict[str, Any]:
        """The keyword arguments of :meth:`ExternalEnv.reply` for habitat's observation ``obs`` in the
        running episode."""
        for key in ("gps", "compass"):
            if obs.get(key) is None:
                raise EpisodeError(
                    f"habitat's observations have no `{key}`: add the gps_sensor and compass_sensor to the task's "
                    f"lab_sensors (the ObjectNav configs have them)"
                )
        rgb = np.asarray(obs["rgb"])
        if rgb.ndim == 3 and rgb.shape[2] == 4:
            rgb = rgb[:, :, :3]
        if rgb.dtype != np.uint8:
            raise CameraMismatch(f"rgb: habitat gave {rgb.dtype} images; the agent takes uint8")
        depth = depth_to_metres(
            obs["depth"],
            normalized=self.depth_normalized,
            min_depth_m=self.min_depth_m,
            max_depth_m=self.max_depth_m,
            far_invalid=self.far_depth_invalid,
        )
        pose = gps_compass_to_pose(obs["gps"], obs["compass"])
        metrics, why = habitat_metrics(self.env.get_metrics())
        if metrics is None:
            self.warn("metrics", f"{why}; replies carry no metrics")
        return {
            "rgb": np.ascontiguousarray(rgb),
            "depth": depth,
            "pose": pose,
            "goal": self.goal,
            "tilt_deg": self.tilt_deg,
            "done": bool(self.env.episode_over),
            "collided": bool(collided),
            "metrics": metrics,
            "episode_id": self.episode_id,
            "step": self.steps,
        }

    def _collided(self) -> bool:
        try:
            c = self.env.get_metrics().get("collisions")
        except Exception:
            c = None
        if isinstance(c, Mapping) and "is_collision" in c:
            return bool(c["is_collision"])
        sim = getattr(self.env, "sim", None)
        return bool(getattr(sim, "previous_step_collided", False))

    # -- one command -----------------------------------------------------------------------

    def reset(self, cmd: Any) -> Dict[str, Any]:
        """Starts the episode of a reset command; the reply to it."""
        if self.episode_offset is not None:
            episodes = list(getattr(self.env, "episodes", []) or [])
            k = self.episode_offset + cmd.episode_index
            if k >= len(episodes):
                raise EpisodeError(
                    f"the agent asks for episode {cmd.episode_index} (dataset episode {k}) but the dataset has "
                    f"{len(episodes)}: lower --episodes or --episode-offset"
                )
            self.env.current_episode = episodes[k]
        obs = self.env.reset()
        self.check_camera(obs, cmd)
        self.episode_index = cmd.episode_index
        self.steps = 0
        self.tilt_deg = 0.0
        self.goal = self.goal_of(obs, self.env.current_episode)
        self.episode_id = episode_id_of(self.env.current_episode)
        self.episodes_started += 1
        self._last_obs = obs
        return self.reply_for(obs)

    def step(self, cmd: Any) -> Dict[str, Any]:
        """Applies an action command in the running episode; the reply to it."""
        name = cmd.action
        if name not in ACTIONS:
            raise ValueError(f"action: the agent sent {name!r}; this peer knows {list(ACTIONS)}")
        assert self._last_obs is not None
        collided = False
        obs = self._last_obs
        if self.env.episode_over:
            pass  # habitat refuses steps after the end; the reply repeats the last frame with done
        elif name in ("look_up", "look_down") and abs(
            self.tilt_deg + (self.tilt_step_deg if name == "look_up" else -self.tilt_step_deg)
        ) > self.max_tilt_deg + 1e-6:
            self.looks_refused += 1
            self.warn(
                "tilt",
                f"{name} at tilt {self.tilt_deg:g} degrees would pass +-{self.max_tilt_deg:g}; not applied "
                f"(the reply repeats the last frame)",
            )
        else:
            habitat_name = self.action_names.get(name)
            if habitat_name is None:
                raise EpisodeError(
                    f"the agent sent {name} but habitat's task has no such action "
                    f"(its actions: {_action_keys(getattr(self.env, 'action_space', None))}); add {name} to the "
                    f"task's actions"
                )
            obs = self.env.step({"action": habitat_name})
            if name == "look_up":
                self.tilt_deg += self.tilt_step_deg
            elif name == "look_down":
                self.tilt_deg -= self.tilt_step_deg
            collided = self._collided()
            self._last_obs = obs
        self.steps += 1
        return self.reply_for(obs, collided=collided)

    def handle(self, cmd: Any) -> Optional[Dict[str, Any]]:
        """The reply to one command (reset or action) as :meth:`ExternalEnv.reply`'s keyword
        arguments, or ``None`` for an action of an episode this peer has not started (the peer
        was restarted mid-episode: the runtime gives that episode up and resets the next)."""
        if cmd.kind == "reset":
            return self.reset(cmd)
        if cmd.kind != "action":
            return None
        if self.episode_index != cmd.episode_index or self._last_obs is None:
            self.commands_ignored += 1
            self.warn(
                f"orphan{cmd.episode_index}",
                f"an action for episode {cmd.episode_index}, which this peer did not start; ignored "
                f"(the agent will give that episode up and reset the next one)",
            )
            return None
        return self.step(cmd)

    # -- the loop --------------------------------------------------------------------------

    def serve(self, timeout_s: Optional[float] = None) -> str:
        """Answers the runtime's commands until it ends the run (or ``timeout_s`` seconds pass
        without a command); returns why it stopped (``"end"``, ``"timeout"``)."""
        ext = ExternalEnv(prefix=self.prefix)
        print(f"habitat_peer: up on prefix {self.prefix!r}; waiting for the agent", file=self.log, flush=True)
        try:
            for cmd in ext.commands(timeout_s=timeout_s, close=False):
                reply = self.handle(cmd)
                if reply is not None:
                    ext.reply(cmd, **reply)
        finally:
            ext.close()
        print(
            f"habitat_peer: stopped ({ext.stop_reason}) after {self.episodes_started} episodes and {ext.replies} replies"
            + (f"; {self.looks_refused} looks past the tilt limit not applied" if self.looks_refused else ""),
            file=self.log,
            flush=True,
        )
        return ext.stop_reason or "closed"


# -- command line --------------------------------------------------------------------------------


def _make_env(config_path: str, overrides: Sequence[str]) -> Tuple[Any, Any]:
    try:
        import habitat  # noqa: F401  (only here: the rest of the file works without it)
    except ImportError:
        raise SystemExit("habitat-lab is not installed; see bridges/python/README.md") from None
    if overrides:
        config = habitat.get_config(config_path, overrides=list(overrides))
    else:
        config = habitat.get_config(config_path)
    return habitat.Env(config=config), config


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config", help="habitat-lab ObjectNav config (YAML), e.g. benchmark/nav/objectnav/objectnav_hm3d.yaml")
    ap.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                    help="habitat config override (repeatable), e.g. habitat.dataset.split=val")
    ap.add_argument("--prefix", default=DEFAULT_PREFIX, help="iceoryx2 prefix ([runtime.external] prefix)")
    ap.add_argument("--timeout", type=float, default=None, help="stop after this many seconds without a command")
    ap.add_argument("--episode-offset", type=int, default=None,
                    help="episode k of the agent is the dataset's episode OFFSET + k (default: habitat's episode order)")
    ap.add_argument("--depth-normalized", action=argparse.BooleanOptionalAction, default=None,
                    help="habitat's depth is normalised to 0..1 (default: the config's normalize_depth, else yes)")
    ap.add_argument("--min-depth", type=float, default=None, help="habitat's min_depth, metres (default: the config's, else 0.5)")
    ap.add_argument("--max-depth", type=float, default=None, help="habitat's max_depth, metres (default: the config's, else 5)")
    ap.add_argument("--keep-far-depth", action="store_true",
                    help="keep readings at max_depth (default: they become 0, no reading, as in the built-in world)")
    ap.add_argument("--tilt-step", type=float, default=None, help="habitat's tilt_angle, degrees (default: the config's, else 30)")
    ap.add_argument("--max-tilt", type=float, default=90.0, help="refuse looks past this tilt, degrees (at most 90)")
    a = ap.parse_args(argv)

    env, config = _make_env(a.config, a.override)
    s = sensor_settings(config)
    for key, val in (("depth_normalized", a.depth_normalized), ("min_depth_m", a.min_depth),
                     ("max_depth_m", a.max_depth), ("tilt_step_deg", a.tilt_step)):
        if val is not None:
            s[key] = val
    try:
        with env:
            peer = HabitatPeer(
                env,
                prefix=a.prefix,
                depth_normalized=s.get("depth_normalized", True),
                min_depth_m=s.get("min_depth_m", 0.5),
                max_depth_m=s.get("max_depth_m", 5.0),
                far_depth_invalid=not a.keep_far_depth,
                tilt_step_deg=s.get("tilt_step_deg", 30.0),
                max_tilt_deg=a.max_tilt,
                episode_offset=a.episode_offset,
                hfov_deg=s.get("hfov_deg"),
                camera_height_m=s.get("camera_height_m"),
            )
            reason = peer.serve(timeout_s=a.timeout)
    except (CameraMismatch, EpisodeError, ValueError) as e:
        print(f"habitat_peer: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("habitat_peer: interrupted", file=sys.stderr)
        return 130
    return 0 if reason == "end" else 1


if __name__ == "__main__":
    sys.exit(main())

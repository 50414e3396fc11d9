"""The peer side of the external-environment contract: :class:`ExternalEnv`.

A peer (a robot driver, a simulator adapter, a log replay) is the agent's environment. The
runtime publishes one command per ``reset`` / ``step`` on ``peer/command`` and waits for the
observation that echoes its ``seq`` on ``peer/observation``::

    from trihelper_bridge import ExternalEnv

    with ExternalEnv(prefix="trihelper_peer_") as env:
        for cmd in env.commands():
            if cmd.kind == "reset":
                ...  # start episode cmd.episode_index
            else:
                ...  # apply cmd.action ("move_forward", ...)
            env.reply(cmd, rgb=rgb, depth=depth, pose=(x, y, yaw), goal=goal_id, done=done)

Everything :meth:`ExternalEnv.reply` sends is checked first (a clear ``ValueError`` naming the
field); the arrays are copied once, straight into the loaned shared-memory chunk.
"""

from __future__ import annotations

import ctypes
import math
import numbers
import time
from dataclasses import dataclass
from typing import Any, Iterator, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .contract import (
    ACTIONS,
    COMMAND_SERVICE,
    DEFAULT_PREFIX,
    EPISODE_ID_BYTES,
    GOAL_CATEGORIES,
    KIND_ACTION,
    KIND_END,
    KIND_RESET,
    MAX_HEIGHT,
    MAX_WIDTH,
    OBSERVATION_SERVICE,
    PeerCommand,
    PeerObservation,
)

__all__ = ["Camera", "Command", "ExternalEnv", "goal_id", "validate_reply", "Reply"]

_KIND_NAMES = {KIND_RESET: "reset", KIND_ACTION: "action", KIND_END: "end"}

# Offsets of the observation's fields in the chunk.
_OFF_EPISODE_ID = PeerObservation.episode_id.offset
_OFF_RGB = PeerObservation.rgb.offset
_OFF_DEPTH = PeerObservation.depth.offset
_HEADER_BYTES = _OFF_RGB  # everything before the images


@dataclass(frozen=True)
class Camera:
    """The camera the agent expects (its ``[world]`` config): the reply's images must be this size.

    The agent's model (``docs/contract.md``, "The camera"): a pinhole without distortion and with
    square pixels, focal length ``(width / 2) / tan(hfov_deg / 2)`` pixels on both axes,
    principal point ``((width - 1) / 2, (height - 1) / 2)``, optical centre ``camera_height_m``
    above the floor straight above the pose, tilt a pitch about the camera's horizontal axis.
    Depth is metres along the optical axis; 0 (no reading) for anything nearer than
    ``min_depth_m`` or beyond ``max_depth_m``.
    """

    width: int
    height: int
    hfov_deg: float
    camera_height_m: float
    min_depth_m: float
    max_depth_m: float


@dataclass(frozen=True)
class Command:
    """One command of the runtime.

    ``kind`` is ``"reset"`` (start episode ``episode_index``; answer with its first observation),
    ``"action"`` (apply ``action``; answer with the next observation) or ``"end"`` (the run is
    over; :meth:`ExternalEnv.commands` stops there and never yields it).
    """

    seq: int
    episode_index: int
    kind: str
    #: With ``kind == "action"``: ``"stop"``, ``"move_forward"``, ``"turn_left"``,
    #: ``"turn_right"``, ``"look_up"`` or ``"look_down"``; ``None`` otherwise.
    action: Optional[str]
    #: habitat's action id (0 stop ... 5 look_down); ``None`` unless ``kind == "action"``.
    action_id: Optional[int]
    #: The episode's step limit (the agent's ``world.max_steps``, 500 by default). The agent ends
    #: the episode after this many actions by itself; reply ``done=True`` earlier only to end it
    #: for a reason of the peer's own (recorded as ``env_ended``).
    max_steps: int
    camera: Camera

    @property
    def is_reset(self) -> bool:
        return self.kind == "reset"

    @property
    def width(self) -> int:
        return self.camera.width

    @property
    def height(self) -> int:
        return self.camera.height

    @staticmethod
    def from_payload(p: PeerCommand) -> "Command":
        kind = _KIND_NAMES.get(int(p.kind), f"unknown({int(p.kind)})")
        action_id = int(p.action) if kind == "action" else None
        action = None
        if action_id is not None:
            action = ACTIONS[action_id] if action_id < len(ACTIONS) else f"unknown({action_id})"
        return Command(
            seq=int(p.seq),
            episode_index=int(p.episode_index),
            kind=kind,
            action=action,
            action_id=action_id,
            max_steps=int(p.max_steps),
            camera=Camera(
                width=int(p.width),
                height=int(p.height),
                hfov_deg=float(p.hfov_deg),
                camera_height_m=float(p.camera_height_m),
                min_depth_m=float(p.min_depth_m),
                max_depth_m=float(p.max_depth_m),
            ),
        )


def goal_id(goal: Union[int, str, np.integer]) -> int:
    """The runtime's goal id of ``goal``: an id 0..5 or a name (``"chair"``, ``"tv_monitor"``, ...)."""
    if isinstance(goal, str):
        name = goal.strip().lower().replace(" ", "_")
        aliases = {"tv": "tv_monitor", "tvmonitor": "tv_monitor", "potted_plant": "plant", "couch": "sofa"}
        name = aliases.get(name, name)
        if name not in GOAL_CATEGORIES:
            raise ValueError(f"goal: unknown category {goal!r}; the runtime's goals are {list(GOAL_CATEGORIES)}")
        return GOAL_CATEGORIES.index(name)
    if isinstance(goal, (bool, np.bool_)) or not isinstance(goal, (numbers.Integral, np.integer)):
        raise ValueError(f"goal: expected a category id (int) or name (str), got {type(goal).__name__}")
    g = int(goal)
    if not 0 <= g < len(GOAL_CATEGORIES):
        raise ValueError(f"goal: id {g} is not a goal category (0..{len(GOAL_CATEGORIES) - 1}: {list(GOAL_CATEGORIES)})")
    return g


def _finite(name: str, v: Any) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (numbers.Real, np.floating, np.integer)):
        raise ValueError(f"{name}: expected a number, got {type(v).__name__}")
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"{name}: must be finite, got {f}")
    return f


def _flag(name: str, v: Any) -> bool:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (numbers.Integral, np.integer)) and int(v) in (0, 1):
        return bool(v)
    raise ValueError(f"{name}: expected a bool, got {v!r}")


@dataclass(frozen=True)
class Reply:
    """A checked reply, ready to be written (what :func:`validate_reply` returns)."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W), floating
    x: float
    y: float
    yaw: float
    tilt_deg: float
    goal: int
    done: bool
    collided: bool
    metrics: Optional[Tuple[float, float, float, float]]  # success, spl, soft_spl, dtg
    episode_id: bytes
    step: Optional[int]


def validate_reply(
    cmd: Command,
    *,
    rgb: Any,
    depth: Any,
    pose: Sequence[float],
    goal: Union[int, str],
    tilt_deg: float = 0.0,
    done: bool = False,
    collided: bool = False,
    metrics: Optional[Mapping[str, Any]] = None,
    episode_id: Optional[str] = None,
    step: Optional[int] = None,
) -> Reply:
    """Checks a reply to ``cmd`` the way the runtime will; raises ``ValueError`` naming the field.

    ``rgb``: ``uint8`` array of shape ``(height, width, 3)``; ``depth``: floating array (float32
    best; float64 / float16 are converted while copied) of shape ``(height, width)`` or
    ``(height, width, 1)``, metres, 0 = no reading; width and height are the command's camera.
    ``pose``: ``(x, y, yaw)`` relative to the episode start, metres forward / left and radians
    counter-clockwise, finite. ``tilt_deg``: finite, within [-90, 90]. ``goal``: id 0..5 or name.
    ``metrics``: ``None`` or a mapping with ``success`` (bool or 0/1), ``spl``, ``soft_spl`` and
    ``dtg`` (or ``distance_to_goal``), finite. ``episode_id``: at most 64 bytes of UTF-8.
    ``done``: this observation ends the episode. The agent ends it by itself after its stop and
    after ``cmd.max_steps`` actions; ``done=True`` in the reply to another action before that
    ends it for the peer's own reason, and the agent records ``env_ended``. In the reply to a
    reset it does not skip the episode (its first step then fails).
    """
    if not isinstance(cmd, Command):
        raise ValueError(f"cmd: expected a Command from ExternalEnv.commands(), got {type(cmd).__name__}")
    if cmd.kind not in ("reset", "action"):
        raise ValueError(f"cmd: a {cmd.kind!r} command takes no reply")
    w, h = cmd.camera.width, cmd.camera.height
    if not (1 <= w <= MAX_WIDTH and 1 <= h <= MAX_HEIGHT):
        raise ValueError(f"cmd: camera {w}x{h} is outside 1x1..{MAX_WIDTH}x{MAX_HEIGHT}")

    if not isinstance(rgb, np.ndarray):
        raise ValueError(f"rgb: expected a numpy array of shape ({h}, {w}, 3), got {type(rgb).__name__}")
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb: dtype must be uint8, got {rgb.dtype}")
    if rgb.shape != (h, w, 3):
        raise ValueError(
            f"rgb: shape must be (height, width, 3) = ({h}, {w}, 3), the camera the command asked for; got {rgb.shape}"
        )

    if not isinstance(depth, np.ndarray):
        raise ValueError(f"depth: expected a numpy array of shape ({h}, {w}), got {type(depth).__name__}")
    if not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(f"depth: dtype must be floating (float32, metres), got {depth.dtype}")
    if depth.shape == (h, w, 1):
        depth = depth[:, :, 0]
    if depth.shape != (h, w):
        raise ValueError(
            f"depth: shape must be (height, width) = ({h}, {w}) (or ({h}, {w}, 1)), the camera the command "
            f"asked for; got {depth.shape}"
        )

    try:
        px, py, pyaw = pose
    except (TypeError, ValueError):
        raise ValueError(f"pose: expected (x, y, yaw), got {pose!r}") from None
    x = _finite("pose.x", px)
    y = _finite("pose.y", py)
    yaw = _finite("pose.yaw", pyaw)
    tilt = _finite("tilt_deg", tilt_deg)
    if abs(tilt) > 90.0:
        raise ValueError(f"tilt_deg: {tilt} is outside [-90, 90]")
    g = goal_id(goal)
    d = _flag("done", done)
    c = _flag("collided", collided)

    m = None
    if metrics is not None:
        if not isinstance(metrics, Mapping):
            raise ValueError(f"metrics: expected None or a dict, got {type(metrics).__name__}")
        dtg = metrics.get("dtg", metrics.get("distance_to_goal"))
        for key, v in (("success", metrics.get("success")), ("spl", metrics.get("spl")), ("dtg", dtg)):
            if v is None:
                raise ValueError(f"metrics.{key}: missing (give success, spl and dtg; soft_spl is optional, default 0)")
        soft = metrics.get("soft_spl", 0.0)
        success = metrics["success"]
        if isinstance(success, (bool, np.bool_)):
            s = 1.0 if success else 0.0
        else:
            s = _finite("metrics.success", success)
            if not 0.0 <= s <= 1.0:
                raise ValueError(f"metrics.success: expected a bool or 0..1, got {s}")
        m = (s, _finite("metrics.spl", metrics["spl"]), _finite("metrics.soft_spl", soft), _finite("metrics.dtg", dtg))

    eid = b""
    if episode_id is not None:
        if not isinstance(episode_id, str):
            raise ValueError(f"episode_id: expected a str, got {type(episode_id).__name__}")
        eid = episode_id.encode("utf-8")
        if len(eid) > EPISODE_ID_BYTES:
            raise ValueError(f"episode_id: {len(eid)} bytes of UTF-8, at most {EPISODE_ID_BYTES}: {episode_id!r}")
        if b"\0" in eid:
            raise ValueError("episode_id: must not contain NUL characters")

    if step is not None:
        if isinstance(step, bool) or not isinstance(step, (numbers.Integral, np.integer)) or not 0 <= int(step) < 2**32:
            raise ValueError(f"step: expected an int in 0..2^32, got {step!r}")
        step = int(step)
    return Reply(rgb, depth, x, y, yaw, tilt, g, d, c, m, eid, step)


class ExternalEnv:
    """The peer's end of the bridge: receives the runtime's commands, sends observations.

    ``prefix`` is the iceoryx2 global prefix, ``[runtime.external] prefix`` of the agent
    (default ``trihelper_peer_``). Creates (or opens, whichever side comes first) the two
    services with the settings the runtime uses, a subscriber to the commands and a publisher
    of observations. Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, prefix: str = DEFAULT_PREFIX, *, node_name: str = "trihelper_peer", spin_s: float = 0.002):
        if not (
            isinstance(prefix, str)
            and 1 <= len(prefix) <= 32
            and all(ch.isascii() and (ch.isalnum() or ch == "_") for ch in prefix)
        ):
            raise ValueError(f"prefix: {prefix!r} must be 1..=32 ASCII letters, digits or `_` (as [runtime.external] prefix)")
        import iceoryx2 as iox  # the rest of the package works without it

        self._iox = iox
        self.prefix = prefix
        self.spin_s = spin_s
        #: Commands dropped because a newer one had already arrived (the runtime gave up on them).
        self.skipped_commands = 0
        #: Replies sent.
        self.replies = 0
        #: True once the runtime sent "end".
        self.ended = False
        #: Why :meth:`commands` stopped: ``"end"``, ``"timeout"``, ``"interrupted"``, ``"closed"``.
        self.stop_reason: Optional[str] = None
        self._goal: dict = {}  # episode_index -> goal id of its reset reply
        self._steps: dict = {}  # episode_index -> steps since its reset
        self._closed = False

        cfg = iox.config.default()
        cfg.global_cfg.prefix = iox.FileName.new(prefix)
        self._node = (
            iox.NodeBuilder.new()
            .name(iox.NodeName.new(node_name))
            .config(cfg)
            .signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )
        # Same settings as the runtime (runtime/src/bridge/external.rs): whoever comes first
        # creates the service, the other opens it, and the settings agree either way.
        self._command_service = (
            self._node.service_builder(iox.ServiceName.new(COMMAND_SERVICE))
            .publish_subscribe(PeerCommand)
            .max_publishers(1)
            .max_subscribers(2)
            .subscriber_max_buffer_size(4)
            .history_size(0)
            .enable_safe_overflow(True)
            .open_or_create()
        )
        self._observation_service = (
            self._node.service_builder(iox.ServiceName.new(OBSERVATION_SERVICE))
            .publish_subscribe(PeerObservation)
            .max_publishers(2)
            .max_subscribers(1)
            .subscriber_max_buffer_size(2)
            .history_size(0)
            .enable_safe_overflow(True)
            .open_or_create()
        )
        self._subscriber = self._command_service.subscriber_builder().create()
        self._publisher = self._observation_service.publisher_builder().create()

    # -- lifecycle -------------------------------------------------------------------------

    def close(self) -> None:
        """Releases the ports and the node (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for port in ("_subscriber", "_publisher"):
            p = getattr(self, port, None)
            if p is not None:
                try:
                    p.delete()
                except Exception:  # already released
                    pass
                setattr(self, port, None)
        self._command_service = None
        self._observation_service = None
        self._node = None

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> "ExternalEnv":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def runtime_connected(self) -> bool:
        """Whether the runtime's observation subscriber exists (the agent is up)."""
        if self._closed:
            return False
        return self._observation_service.dynamic_config.number_of_subscribers > 0

    # -- commands --------------------------------------------------------------------------

    def recv(self, timeout_s: Optional[float] = None) -> Optional[Command]:
        """The next command, or ``None`` after ``timeout_s`` seconds without one (``None``: wait).

        When several commands are queued only the newest is returned: the runtime sends one
        command at a time and moves on only after giving up on the previous one.
        """
        if self._closed:
            raise RuntimeError("ExternalEnv is closed")
        deadline = None if timeout_s is None else time.monotonic() + max(0.0, timeout_s)
        spin_until = time.monotonic() + self.spin_s
        while True:
            newest = None
            while True:
                sample = self._subscriber.receive()
                if sample is None:
                    break
                try:
                    cmd = Command.from_payload(sample.payload().contents)
                finally:
                    sample.delete()
                if newest is not None:
                    self.skipped_commands += 1
                newest = cmd
            if newest is not None:
                return newest
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                return None
            if now >= spin_until:
                time.sleep(50e-6)

    def commands(self, timeout_s: Optional[float] = None, *, close: bool = True) -> Iterator[Command]:
        """Yields the runtime's reset and action commands until it sends "end".

        Stops also when no command came for ``timeout_s`` seconds (``None``: wait for ever) and on
        Ctrl-C (the ``KeyboardInterrupt`` is re-raised after the clean-up). :attr:`stop_reason`
        says which. With ``close=True`` the env is closed when the loop ends, however it ends.
        """
        try:
            while True:
                try:
                    cmd = self.recv(timeout_s)
                except KeyboardInterrupt:
                    self.stop_reason = "interrupted"
                    raise
                if cmd is None:
                    self.stop_reason = "timeout"
                    return
                if cmd.kind == "end":
                    self.ended = True
                    self.stop_reason = "end"
                    return
                if cmd.kind not in ("reset", "action"):
                    self.skipped_commands += 1
                    continue
                if cmd.kind == "reset":
                    self._steps[cmd.episode_index] = 0
                yield cmd
        except GeneratorExit:
            if self.stop_reason is None:
                self.stop_reason = "closed"
            raise
        finally:
            if close:
                self.close()

    # -- replies ---------------------------------------------------------------------------

    def reply(
        self,
        cmd: Command,
        *,
        rgb: np.ndarray,
        depth: np.ndarray,
        pose: Sequence[float],
        goal: Union[int, str, None] = None,
        tilt_deg: float = 0.0,
        done: bool = False,
        collided: bool = False,
        metrics: Optional[Mapping[str, Any]] = None,
        episode_id: Optional[str] = None,
        step: Optional[int] = None,
    ) -> None:
        """Answers ``cmd`` with one observation (see :func:`validate_reply` for the fields).

        ``goal`` may be left out after the episode's reset reply (the episode's goal is kept);
        ``step`` defaults to the steps since the reset. Raises ``ValueError`` naming the field
        before anything is sent.
        """
        if self._closed:
            raise RuntimeError("ExternalEnv is closed")
        if goal is None:
            goal = self._goal.get(cmd.episode_index) if cmd.kind == "action" else None
            if goal is None:
                raise ValueError("goal: required in the reply to a reset (a category id 0..5 or name)")
        r = validate_reply(
            cmd,
            rgb=rgb,
            depth=depth,
            pose=pose,
            goal=goal,
            tilt_deg=tilt_deg,
            done=done,
            collided=collided,
            metrics=metrics,
            episode_id=episode_id,
            step=step,
        )
        if cmd.kind == "reset":
            steps = 0
        else:
            steps = self._steps.get(cmd.episode_index, 0) + 1
        self._steps[cmd.episode_index] = steps
        if r.step is None:
            r = Reply(**{**r.__dict__, "step": steps})
        sample = self._publisher.loan_uninit()
        try:
            write_observation(sample.payload_ptr, cmd, r)
        except BaseException:
            sample.delete()
            raise
        sample.assume_init().send()
        self.replies += 1
        if cmd.kind == "reset":
            self._goal[cmd.episode_index] = r.goal


def write_observation(addr: int, cmd: Command, r: Reply) -> None:
    """Writes the checked reply ``r`` to ``cmd`` into the ``PeerObservation`` at address ``addr``.

    The header field by field, the images with one copy each into the used part of the arrays.
    """
    w, h = cmd.camera.width, cmd.camera.height
    ctypes.memset(addr, 0, _HEADER_BYTES)  # padding and the episode id's tail: no stale bytes
    p = PeerObservation.from_address(addr)
    p.seq = cmd.seq
    p.episode_index = cmd.episode_index
    p.step = r.step or 0
    p.goal = r.goal
    p.done = 1 if r.done else 0
    p.collided = 1 if r.collided else 0
    p.width = w
    p.height = h
    p.x, p.y, p.yaw = r.x, r.y, r.yaw
    p.tilt_deg = r.tilt_deg
    if r.metrics is not None:
        p.has_metrics = 1
        p.success, p.spl, p.soft_spl, p.dtg = r.metrics
    if r.episode_id:
        ctypes.memmove(addr + _OFF_EPISODE_ID, r.episode_id, len(r.episode_id))
    n = w * h
    rgb_view = np.frombuffer((ctypes.c_uint8 * (n * 3)).from_address(addr + _OFF_RGB), dtype=np.uint8)
    np.copyto(rgb_view.reshape(h, w, 3), r.rgb)
    depth_view = np.frombuffer((ctypes.c_float * n).from_address(addr + _OFF_DEPTH), dtype=np.float32)
    np.copyto(depth_view.reshape(h, w), r.depth, casting="same_kind")


def read_observation(addr: int) -> dict:
    """Decodes the ``PeerObservation`` at ``addr`` (tests and tools): header fields as a dict, the
    images as read-only numpy views of the used part (valid while the memory is)."""
    p = PeerObservation.from_address(addr)
    w, h = int(p.width), int(p.height)
    n = w * h
    out = {name: getattr(p, name) for name, _ in PeerObservation._fields_ if name not in ("episode_id", "rgb", "depth")}
    out["episode_id"] = bytes(p.episode_id).split(b"\0", 1)[0].decode("utf-8", "replace")
    rgb = np.frombuffer((ctypes.c_uint8 * (n * 3)).from_address(addr + _OFF_RGB), dtype=np.uint8).reshape(h, w, 3)
    depth = np.frombuffer((ctypes.c_float * n).from_address(addr + _OFF_DEPTH), dtype=np.float32).reshape(h, w)
    rgb.flags.writeable = False
    depth.flags.writeable = False
    out["rgb"], out["depth"] = rgb, depth
    return out

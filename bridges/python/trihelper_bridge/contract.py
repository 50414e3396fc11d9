"""The two payloads of the TriHelper-RT external-environment contract, as ctypes structures.

The Rust side (``runtime/src/bridge/contract.rs``) defines ``PeerCommand`` (runtime -> peer) and
``PeerObservation`` (peer -> runtime) as ``#[repr(C)]`` structs. The classes below mirror them
field by field, in the same order and with the same types, so that ctypes lays them out exactly
as the binary does. ``contract.json`` (next to this file) is ``trihelper contract --json`` of the
build this package was written against; :func:`check_layouts` compares every field's offset and
size, and each type's size and alignment, with ctypes, and this module runs it at import: a
package whose mirrors disagree with its contract refuses to import. :func:`check_against_binary`
does the same against a live ``trihelper`` executable.
"""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
from importlib import resources
from typing import Any, Dict, Iterable, Optional, Type

__all__ = [
    "ACTIONS",
    "COMMAND_SERVICE",
    "CONTRACT_VERSION",
    "ContractMismatch",
    "DEFAULT_PREFIX",
    "EPISODE_ID_BYTES",
    "GOAL_CATEGORIES",
    "KIND_ACTION",
    "KIND_END",
    "KIND_RESET",
    "MAX_HEIGHT",
    "MAX_PIXELS",
    "MAX_WIDTH",
    "OBSERVATION_SERVICE",
    "PAYLOADS",
    "PeerCommand",
    "PeerObservation",
    "check_against_binary",
    "check_layouts",
    "load_contract",
]

#: Version of the contract (the ``.vN`` of the type names).
CONTRACT_VERSION = 1
#: Largest image the observation carries (habitat ObjectNav: 640 x 480).
MAX_WIDTH = 640
MAX_HEIGHT = 480
MAX_PIXELS = MAX_WIDTH * MAX_HEIGHT
#: Bytes of ``PeerObservation.episode_id``.
EPISODE_ID_BYTES = 64

#: ``PeerCommand.kind`` values.
KIND_RESET = 1
KIND_ACTION = 2
KIND_END = 3

#: ``PeerCommand.action`` ids, habitat's order.
ACTIONS = ("stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down")

#: Goal category ids the runtime accepts (habitat HM3D ObjectNav task ids).
GOAL_CATEGORIES = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")

#: Services, under the iceoryx2 global prefix.
COMMAND_SERVICE = "peer/command"
OBSERVATION_SERVICE = "peer/observation"
#: ``[runtime.external] prefix`` default.
DEFAULT_PREFIX = "trihelper_peer_"


class ContractMismatch(RuntimeError):
    """The ctypes mirrors disagree with a contract (``type_name`` and ``field`` say where)."""

    def __init__(self, message: str, type_name: str = "", field: Optional[str] = None):
        super().__init__(message)
        self.type_name = type_name
        self.field = field


class PeerCommand(ctypes.Structure):
    """Runtime -> peer: start an episode, apply an action, or end the run (48 bytes)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("episode_index", ctypes.c_uint64),
        ("kind", ctypes.c_uint8),
        ("action", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 2),
        ("max_steps", ctypes.c_uint32),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("hfov_deg", ctypes.c_float),
        ("camera_height_m", ctypes.c_float),
        ("min_depth_m", ctypes.c_float),
        ("max_depth_m", ctypes.c_float),
    ]

    @staticmethod
    def type_name() -> str:
        return "th::PeerCommand.v1"


class PeerObservation(ctypes.Structure):
    """Peer -> runtime: one observation, the answer to one command (2,150,536 bytes)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("episode_index", ctypes.c_uint64),
        ("step", ctypes.c_uint32),
        ("goal", ctypes.c_uint32),
        ("done", ctypes.c_uint8),
        ("collided", ctypes.c_uint8),
        ("has_metrics", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("x", ctypes.c_float),
        ("y", ctypes.c_float),
        ("yaw", ctypes.c_float),
        ("tilt_deg", ctypes.c_float),
        ("success", ctypes.c_float),
        ("spl", ctypes.c_float),
        ("soft_spl", ctypes.c_float),
        ("dtg", ctypes.c_float),
        ("_pad2", ctypes.c_uint32),
        ("episode_id", ctypes.c_uint8 * EPISODE_ID_BYTES),
        ("rgb", ctypes.c_uint8 * (MAX_PIXELS * 3)),
        ("depth", ctypes.c_float * MAX_PIXELS),
    ]

    @staticmethod
    def type_name() -> str:
        return "th::PeerObservation.v1"


#: The payload classes by Rust type name.
PAYLOADS: Dict[str, Type[ctypes.Structure]] = {
    PeerCommand.type_name(): PeerCommand,
    PeerObservation.type_name(): PeerObservation,
}

#: What each payload's service is and who publishes it (as ``trihelper contract --json`` says).
_SERVICES = {
    PeerCommand.type_name(): (COMMAND_SERVICE, "runtime"),
    PeerObservation.type_name(): (OBSERVATION_SERVICE, "peer"),
}

_SCALARS = {
    ctypes.c_uint8: "u8",
    ctypes.c_uint16: "u16",
    ctypes.c_uint32: "u32",
    ctypes.c_uint64: "u64",
    ctypes.c_int8: "i8",
    ctypes.c_int16: "i16",
    ctypes.c_int32: "i32",
    ctypes.c_int64: "i64",
    ctypes.c_float: "f32",
    ctypes.c_double: "f64",
}


def _ty_name(ct: Any) -> str:
    """The contract's spelling of a ctypes field type: ``u8``, ``f32``, ``u8[64]``."""
    if isinstance(ct, type) and issubclass(ct, ctypes.Array):
        return f"{_ty_name(ct._type_)}[{ct._length_}]"
    for k, v in _SCALARS.items():
        if ct is k:
            return v
    return getattr(ct, "__name__", repr(ct))


def load_contract(path: Optional[os.PathLike] = None) -> Dict[str, Any]:
    """The contract JSON: the packaged ``contract.json``, or the file at ``path``."""
    if path is None:
        text = resources.files(__package__ or "trihelper_bridge").joinpath("contract.json").read_text("utf-8")
    else:
        with open(path, "r", encoding="utf-8") as f:
            text = f.read()
    return json.loads(text)


def _mismatch(type_name: str, field: Optional[str], what: str) -> ContractMismatch:
    where = f"{type_name}.{field}" if field else type_name
    return ContractMismatch(
        f"contract mismatch in {where}: {what} (the Python mirrors in trihelper_bridge/contract.py "
        f"do not match this contract; use the trihelper_bridge of the same TriHelper-RT build)",
        type_name,
        field,
    )


def check_layouts(contract: Dict[str, Any], payloads: Optional[Iterable[Type[ctypes.Structure]]] = None) -> None:
    """Compares the ctypes mirrors with ``contract`` (the ``trihelper contract --json`` document).

    Checks the contract version, each type's service, size and alignment, and every field's name,
    order, type, offset and size. Raises :class:`ContractMismatch` naming the type and the field.
    """
    classes = {c.type_name(): c for c in (payloads if payloads is not None else PAYLOADS.values())}
    version = contract.get("contract_version")
    if version != CONTRACT_VERSION:
        raise _mismatch(
            "contract", "contract_version", f"the contract is version {version}, this package speaks {CONTRACT_VERSION}"
        )
    types = {t.get("type_name"): t for t in contract.get("types", [])}
    for name, cls in classes.items():
        t = types.get(name)
        if t is None:
            raise _mismatch(name, None, f"the contract has no type {name} (it has {sorted(k for k in types if k)})")
        service = _SERVICES.get(name)
        if service is not None and (t.get("service"), t.get("publisher")) != service:
            raise _mismatch(
                name,
                None,
                f"service {t.get('service')!r} published by the {t.get('publisher')}, expected {service[0]!r} "
                f"published by the {service[1]}",
            )
        theirs = t.get("fields", [])
        ours = list(cls._fields_)
        for i, f in enumerate(theirs):
            fname = f.get("name")
            if i >= len(ours):
                raise _mismatch(name, fname, f"field #{i} `{fname}` is missing in the Python mirror")
            oname, otype = ours[i][0], ours[i][1]
            if oname != fname:
                raise _mismatch(name, fname, f"field #{i} is `{fname}` in the contract but `{oname}` in the Python mirror")
            desc = getattr(cls, oname)
            if desc.offset != f.get("offset"):
                raise _mismatch(name, fname, f"offset {f.get('offset')} in the contract, {desc.offset} in ctypes")
            if desc.size != f.get("size"):
                raise _mismatch(name, fname, f"size {f.get('size')} in the contract, {desc.size} in ctypes")
            ty = _ty_name(otype)
            if f.get("ty") is not None and f.get("ty") != ty:
                raise _mismatch(name, fname, f"type {f.get('ty')} in the contract, {ty} in ctypes")
        if len(ours) > len(theirs):
            extra = ours[len(theirs)][0]
            raise _mismatch(name, extra, f"field `{extra}` of the Python mirror is not in the contract")
        if ctypes.sizeof(cls) != t.get("size"):
            raise _mismatch(name, None, f"size {t.get('size')} in the contract, {ctypes.sizeof(cls)} in ctypes")
        if ctypes.alignment(cls) != t.get("align"):
            raise _mismatch(name, None, f"alignment {t.get('align')} in the contract, {ctypes.alignment(cls)} in ctypes")
    kinds = contract.get("kinds")
    if kinds is not None and kinds != {"reset": KIND_RESET, "action": KIND_ACTION, "end": KIND_END}:
        raise _mismatch("contract", "kinds", f"command kinds {kinds} differ from reset=1, action=2, end=3")
    actions = contract.get("actions")
    if actions is not None and tuple(actions) != ACTIONS:
        raise _mismatch("contract", "actions", f"action ids {actions} differ from {list(ACTIONS)}")
    for key, ours_v in (("max_width", MAX_WIDTH), ("max_height", MAX_HEIGHT)):
        if key in contract and contract[key] != ours_v:
            raise _mismatch("contract", key, f"{contract[key]} in the contract, {ours_v} here")


def check_against_binary(trihelper_exe: os.PathLike | str = "trihelper", timeout_s: float = 30.0) -> Dict[str, Any]:
    """Runs ``trihelper contract --json`` and checks the mirrors against what that binary says.

    Returns the binary's contract. Raises :class:`ContractMismatch` on a difference, and
    ``RuntimeError`` when the binary cannot be run or prints something else than the contract.
    """
    exe = os.fspath(trihelper_exe)
    try:
        out = subprocess.run(
            [exe, "contract", "--json"], capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except FileNotFoundError as e:
        raise RuntimeError(f"cannot run {exe!r}: {e} (build it with `cargo build --release`)") from e
    if out.returncode != 0:
        raise RuntimeError(
            f"`{exe} contract --json` exited with {out.returncode}: {out.stderr.strip()[-2000:]} "
            f"(a build older than the external-environment bridge has no `contract` command)"
        )
    try:
        contract = json.loads(out.stdout)
    except json.JSONDecodeError as e:
        raise RuntimeError(f"`{exe} contract --json` did not print JSON: {e}") from e
    check_layouts(contract)
    return contract


# Refuse to import when the mirrors disagree with the packaged contract.
check_layouts(load_contract())

"""trihelper_bridge: be the environment of a TriHelper-RT agent from Python.

The agent (``trihelper run --env external`` / ``trihelper eval --env external``) sends one
command per reset / step over iceoryx2 shared memory; :class:`ExternalEnv` receives them and
sends the observations back. The message layouts are :mod:`trihelper_bridge.contract` (checked
against the packaged ``contract.json`` at import).
"""

from .contract import (
    ACTIONS,
    CONTRACT_VERSION,
    DEFAULT_PREFIX,
    GOAL_CATEGORIES,
    ContractMismatch,
    PeerCommand,
    PeerObservation,
    check_against_binary,
    check_layouts,
    load_contract,
)
from .env import Camera, Command, ExternalEnv, goal_id, validate_reply

__all__ = [
    "ACTIONS",
    "CONTRACT_VERSION",
    "DEFAULT_PREFIX",
    "GOAL_CATEGORIES",
    "Camera",
    "Command",
    "ContractMismatch",
    "ExternalEnv",
    "PeerCommand",
    "PeerObservation",
    "check_against_binary",
    "check_layouts",
    "goal_id",
    "load_contract",
    "validate_reply",
]

__version__ = "0.1.0"

"""The runtime's side of the bridge (runtime/src/bridge/external.rs) in Python, for the tests:
it sends commands and reads the observations that answer them, with the runtime's service settings."""

import gc
import glob
import itertools
import os
import time

import numpy as np

try:
    import iceoryx2 as iox
except ImportError:  # pragma: no cover - the package depends on it
    iox = None

from trihelper_bridge import ACTIONS, PeerCommand, PeerObservation
from trihelper_bridge.contract import KIND_ACTION, KIND_END, KIND_RESET
from trihelper_bridge.env import read_observation


class FakeRuntime:
    """The runtime's side of the bridge (runtime/src/bridge/external.rs), in Python."""

    def __init__(self, prefix):
        cfg = iox.config.default()
        cfg.global_cfg.prefix = iox.FileName.new(prefix)
        self.node = (
            iox.NodeBuilder.new().config(cfg).signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )
        self.command_service = (
            self.node.service_builder(iox.ServiceName.new("peer/command")).publish_subscribe(PeerCommand)
            .max_publishers(1).max_subscribers(2).subscriber_max_buffer_size(4).history_size(0)
            .enable_safe_overflow(True).open_or_create()
        )
        self.observation_service = (
            self.node.service_builder(iox.ServiceName.new("peer/observation")).publish_subscribe(PeerObservation)
            .max_publishers(2).max_subscribers(1).subscriber_max_buffer_size(2).history_size(0)
            .enable_safe_overflow(True).open_or_create()
        )
        self.publisher = self.command_service.publisher_builder().create()
        self.subscriber = self.observation_service.subscriber_builder().create()
        self.seq = 0

    def wait_for_peer(self, timeout_s=10.0):
        t0 = time.monotonic()
        while self.command_service.dynamic_config.number_of_subscribers == 0:
            if time.monotonic() - t0 > timeout_s:
                raise AssertionError("no peer subscribed to peer/command")
            time.sleep(0.005)
        self.publisher.update_connections()

    def send(self, kind, episode=0, action=None, width=8, height=6, max_steps=500):
        self.seq += 1
        self.publisher.send_copy(PeerCommand(
            seq=self.seq, episode_index=episode, kind={"reset": KIND_RESET, "action": KIND_ACTION, "end": KIND_END}[kind],
            action=ACTIONS.index(action) if action else 0, max_steps=max_steps, width=width,
            height=height, hfov_deg=79.0, camera_height_m=0.88, min_depth_m=0.5, max_depth_m=5.0,
        ))
        return self.seq

    def observation(self, seq, timeout_s=10.0):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            s = self.subscriber.receive()
            if s is None:
                time.sleep(0.0005)
                continue
            try:
                o = read_observation(s.payload_ptr)
                o = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in o.items()}
            finally:
                s.delete()
            if o["seq"] == seq:
                return o
        raise AssertionError(f"no answer to command {seq}")

    def exchange(self, *a, **kw):
        return self.observation(self.send(*a, **kw))

    def close(self):
        self.publisher.delete()
        self.subscriber.delete()
        self.command_service = self.observation_service = self.node = None


_count = itertools.count(1)


def unique_prefix(tag):
    """An iceoryx2 prefix no other test (or test run) uses."""
    return f"thtest_{os.getpid()}_{tag}{next(_count)}_"


def remove_prefixes(tag):
    """Removes the 16-byte node-id counter iceoryx2 keeps in /dev/shm per prefix, for this run's."""
    gc.collect()
    for path in glob.glob(f"/dev/shm/thtest_{os.getpid()}_{tag}*"):
        try:
            os.unlink(path)
        except OSError:
            pass

"""A stranger on the bus, for the fault-injection tests: a plain Zenoh peer (no Sapling node) that hears every
real message and, for each, sends back onto its key random bytes, truncations and NaN-substituted copies,
queries the rpc endpoints with garbage, and declares fake liveliness tokens for every service.

Every payload it sends is invalid (none is a forged valid message: keeping those out is what the run's keys and
access control are for), so the run must go on exactly as without it.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter

import numpy as np
import zenoh
from google.protobuf.descriptor import FieldDescriptor

from services.bus import wire
from services.bus.keys import KEYS, QUERIES
from services.bus.session import BusConfig

SERVICES = ("sim", "mapper", "global_planner", "frontier_global", "frontier_local", "controller", "explorer",
            "recorder", "arm_planner", "supervisor")


def _nan_copy(payload: bytes, encoding: str) -> bytes | None:
    """``payload`` with every float field (nested, repeated) set to nan; None when it has none."""
    cls = next((c for c in wire._CODECS if wire.encoding_of(c) == encoding), None)
    if cls is None:
        return None
    msg = wire.proto_type(cls)()
    try:
        msg.ParseFromString(payload)
    except Exception:  # not ours to judge
        return None
    changed = [False]

    def walk(pb) -> None:
        for fd in pb.DESCRIPTOR.fields:
            if fd.type in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
                if fd.is_repeated:
                    values = getattr(pb, fd.name)
                    if len(values):
                        values[len(values) // 2] = math.nan
                        changed[0] = True
                else:
                    setattr(pb, fd.name, math.nan)
                    changed[0] = True
            elif fd.type == FieldDescriptor.TYPE_MESSAGE:
                if fd.is_repeated:
                    items = getattr(pb, fd.name)
                    if len(items) and not (fd.message_type.GetOptions().map_entry):
                        walk(items[len(items) // 2])
                elif pb.HasField(fd.name):
                    walk(getattr(pb, fd.name))

    walk(msg)
    return msg.SerializeToString() if changed[0] else None


class Vandal:
    """Attacks the bus of ``robot`` at ``endpoint`` from a thread until :meth:`stop`; counts what it sent."""

    def __init__(self, endpoint: str, robot: str = "robot0", seed: int = 0, copies_per_s: float = 400.0) -> None:
        conf = BusConfig(robot=robot, listen=(), connect=(endpoint,)).zenoh_config()
        self.session = zenoh.open(conf)
        self.robot = robot
        self.rng = np.random.default_rng(seed)
        self.period = 1.0 / copies_per_s
        self.sent: Counter[str] = Counter()
        self._latest: dict[str, tuple[bytes, str, bytes | None]] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._tokens: list = []
        self._sub = self.session.declare_subscriber(f"sapling/{robot}/**", self._hear)
        self._thread = threading.Thread(target=self._run, name="vandal", daemon=True)

    def _hear(self, sample: zenoh.Sample) -> None:
        with self._lock:
            att = sample.attachment.to_bytes() if sample.attachment is not None else None
            self._latest[str(sample.key_expr)] = (sample.payload.to_bytes(), str(sample.encoding), att)

    def start(self) -> Vandal:
        for service in SERVICES:  # fake instances of every service, some with guessable ids
            for fake in (f"{service}-{'0' * 16}", f"{1 + int(self.rng.integers(30000))}-abcdef", "fake"):
                self._tokens.append(self.session.liveliness().declare_token(
                    f"sapling/{self.robot}/alive/{service}/{fake}"))
                self.sent["token"] += 1
        self._thread.start()
        return self

    def _put(self, key: str, payload: bytes, encoding: str | None, attachment: bytes | None, kind: str) -> None:
        try:
            self.session.put(key, payload, encoding=encoding, attachment=attachment)
            self.sent[kind] += 1
        except zenoh.ZError:
            pass

    def _run(self) -> None:
        queries = [f"sapling/{self.robot}/rpc/{name}" for name in QUERIES]
        topics = [f"sapling/{self.robot}/{spec.path}" for spec in KEYS.values() if spec.kind == "topic"]
        while not self._stop.wait(self.period):
            with self._lock:
                samples = list(self._latest.items())
            if not samples or self.rng.random() < 0.1:  # also the keys nobody has published on yet
                key = topics[int(self.rng.integers(len(topics)))]
                self._put(key, self.rng.bytes(int(self.rng.integers(0, 200))), None, None, "random")
                continue
            key, (payload, encoding, attachment) = samples[int(self.rng.integers(len(samples)))]
            kind = int(self.rng.integers(5))
            if kind == 0:
                junk = self.rng.bytes(int(self.rng.integers(0, 200)))
                self._put(key, junk, None, None, "random")
            elif kind == 1 and len(payload) > 1:  # cut short, the original header: the checksum catches it
                self._put(key, payload[: int(self.rng.integers(1, len(payload)))], encoding, attachment, "truncated")
            elif kind == 2 and len(payload) > 1:  # cut short with a header made for it: the field checks catch it
                cut = payload[: int(self.rng.integers(1, len(payload)))]
                self._put(key, cut, encoding, wire.header(0, cut), "truncated+header")
            elif kind == 3:
                nan = _nan_copy(payload, encoding)
                if nan is not None:
                    self._put(key, nan, encoding, wire.header(0, nan), "nan")
            else:
                junk = self.rng.bytes(int(self.rng.integers(0, 100)))
                query = queries[int(self.rng.integers(len(queries)))]
                try:
                    for _reply in self.session.get(query, payload=junk, encoding=encoding,
                                                   attachment=wire.header(0, junk), timeout=0.5):
                        pass
                    self.sent["query"] += 1
                except zenoh.ZError:
                    pass

    def wait(self, seconds: float) -> None:
        """Let the attack go on for ``seconds`` of wall time (its duration, not a synchronisation)."""
        self._stop.wait(seconds)

    def stop(self) -> Counter[str]:
        self._stop.set()
        self._thread.join(5)
        for token in self._tokens:
            token.undeclare()
        self._sub.undeclare()
        self.session.close()
        return self.sent

    def __enter__(self) -> Vandal:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def attack(endpoint: str, seconds: float, robot: str = "robot0", at_least: int = 0,
           max_seconds: float = 60.0) -> Counter[str]:
    """Attack for ``seconds`` of wall time, and on until at least ``at_least`` of each of random, nan and
    truncated copies were sent (a loaded machine sends fewer per second), at most ``max_seconds``; what was
    sent, by kind."""
    with Vandal(endpoint, robot) as v:
        v.wait(seconds)
        end = time.monotonic() + max_seconds - seconds
        while min(v.sent[k] for k in ("random", "nan", "truncated")) < at_least and time.monotonic() < end:
            v.wait(0.2)
    return v.sent

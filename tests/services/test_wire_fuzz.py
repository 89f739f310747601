"""Fuzzing the wire's gate: whatever arrives, decode() returns a valid message or raises DecodeError, nothing
else. Random bytes, truncations, nan/inf in every float field, wrong types, for every message type."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from google.protobuf.descriptor import FieldDescriptor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from services.bus import messages as m
from services.bus import wire

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def sample(cls: type[m.Message]) -> m.Message:
    """A valid message of every type, with arrays filled in (what real publishers send)."""
    arrays = {
        m.LaserScan: {"ranges": np.array([1.0, np.inf, -np.inf, 2.5], np.float32), "angle_increment": 0.1},
        m.JointState: {"position": np.zeros(6), "velocity": np.ones(6)},
        m.ArmTrajectory: {"t": np.array([0.0, 0.5]), "q": np.zeros((2, 6)), "qd": np.zeros((2, 6))},
        m.OccupancyGrid: {"data": np.array([[0, -1], [100, 5]], np.int8)},
        m.GridUpdate: {"width": 4, "height": 4, "row0": 1, "col0": 1, "data": np.zeros((2, 3), np.int8)},
        m.Path: {"points": np.array([[0.0, 1.0], [2.0, 3.0]])},
        m.Points: {"points": np.array([[0.0, 1.0, 0.5]]), "values": np.array([2.0])},
        m.TreeEdges: {"segments": np.zeros((2, 2, 2))},
        m.WorldInfo: {"boxes": np.array([[1.0, 2.0, 0.5, 1.0, 1.0, 1.0]]), "name": "w"},
        m.PlanReply: {"path": np.zeros((2, 2)), "planner": "p"},
        m.ArmPlanRequest: {"from_q": np.zeros(6), "scene": "s"},
        m.ArmPlanReply: {"t": np.zeros(2), "q": np.zeros((2, 6)), "qd": np.zeros((2, 6)), "qdd": np.zeros((2, 6)),
                         "joint_waypoints": np.zeros((2, 6)), "task_waypoints": np.zeros((1, 3))},
        m.StatusReply: {"services": [m.ServiceStatus(name="a", state="ready")], "run": "r"},
        m.ServiceStats: {"rate_in": {"k": 1.0}, "rejected": {"k|parse": 2}, "service": "s"},
        m.AgentStart: {"run_id": "r", "handle": "explorer#1", "service": "explorer", "argv": ["py", "-m", "x"],
                       "env": {"SAPLING_ROBOT": "r"}, "grace_s": 2.0},
        m.AgentStopped: {"handle": "explorer#1", "exit_code": -9, "known": True},
        m.AgentFiles: {"files": {"logs/explorer.log": b"ok\n", "map.yaml": b"x"}, "tail": "t"},
        m.AgentStatus: {"host": "ws", "processes": [m.AgentProcess("explorer#1", "explorer", 7, None),
                                                    m.AgentProcess("mapper#2", "mapper", 8, 0)]},
    }
    return cls(stamp_ns=1_500_000_000, seq=3, **arrays.get(cls, {}))


TYPES = list(m.MESSAGE_TYPES)
IDS = [c.__name__ for c in TYPES]


def _decode(payload: bytes, cls: type[m.Message], enc: str) -> None:
    """decode() with a header made for the bytes (so the checks behind the checksum are reached)."""
    try:
        out = wire.decode(payload, cls, encoding=enc, attachment=wire.header(1, payload))
    except m.DecodeError as exc:
        assert exc.kind in {"header", "checksum", "type", "parse", "missing", "nonfinite", "range", "shape",
                            "value", "stamp"}
        return
    assert type(out) is cls
    m.check(out)  # whatever passes is valid by every declared limit


@pytest.mark.parametrize("cls", TYPES, ids=IDS)
def test_a_valid_sample_round_trips(cls: type[m.Message]) -> None:
    msg = sample(cls)
    payload, enc = wire.encode(msg)
    back = wire.decode(payload, cls, encoding=enc, attachment=wire.header(3, payload))
    for f in dataclasses.fields(msg):
        a, b = getattr(msg, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            b = b[:, : a.shape[1]] if cls in (m.Path, m.Points) and a.ndim == 2 else b
            np.testing.assert_array_equal(b, a.astype(b.dtype))
        else:
            assert a == b or (isinstance(a, float) and math.isclose(a, b)), (f.name, a, b)


@pytest.mark.parametrize("cls", TYPES, ids=IDS)
@SETTINGS
@given(data=st.binary(max_size=300))
def test_random_bytes_are_a_decode_error(cls: type[m.Message], data: bytes) -> None:
    _decode(data, cls, wire.encoding_of(cls))
    with pytest.raises(m.DecodeError):  # without a header made for them: refused at the header
        wire.decode(data, cls, encoding=wire.encoding_of(cls), attachment=data[:8] or None)


@pytest.mark.parametrize("cls", TYPES, ids=IDS)
@SETTINGS
@given(cut=st.floats(0.0, 1.0, exclude_max=True))
def test_truncations_are_a_decode_error_or_a_valid_message(cls: type[m.Message], cut: float) -> None:
    payload, enc = wire.encode(sample(cls))
    short = payload[: int(cut * len(payload))]
    _decode(short, cls, enc)
    with pytest.raises(m.DecodeError, match="CRC-32"):  # with the original header: the checksum refuses it
        wire.decode(short, cls, encoding=enc, attachment=wire.header(1, payload))


def _float_paths(proto, prefix=()):
    """(path, field descriptor, index or None) of every float value in a protobuf message."""
    for fd in proto.DESCRIPTOR.fields:
        if fd.type in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
            if fd.is_repeated:
                for i in range(len(getattr(proto, fd.name))):
                    yield (*prefix, fd.name), i
            else:
                yield (*prefix, fd.name), None
        elif fd.type == FieldDescriptor.TYPE_MESSAGE and not fd.message_type.GetOptions().map_entry:
            if fd.is_repeated:
                for i, item in enumerate(getattr(proto, fd.name)):
                    yield from _float_paths(item, (*prefix, (fd.name, i)))
            elif proto.HasField(fd.name):
                yield from _float_paths(getattr(proto, fd.name), (*prefix, fd.name))


def _set(proto, path, index, value: float) -> None:
    target = proto
    for step in path[:-1]:
        target = getattr(target, step[0])[step[1]] if isinstance(step, tuple) else getattr(target, step)
    if index is None:
        setattr(target, path[-1], value)
    else:
        getattr(target, path[-1])[index] = value


@pytest.mark.parametrize("cls", TYPES, ids=IDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300])
def test_nan_inf_or_huge_in_any_float_field_is_refused_or_harmless(cls: type[m.Message], bad: float) -> None:
    payload, enc = wire.encode(sample(cls))
    proto = wire.proto_type(cls)()
    proto.ParseFromString(payload)
    paths = list(_float_paths(proto))
    for path, index in paths:
        copy = wire.proto_type(cls)()
        copy.ParseFromString(payload)
        _set(copy, path, index, bad)
        data = copy.SerializeToString()
        if math.isnan(bad):
            with pytest.raises(m.DecodeError):  # nan is never valid anywhere
                wire.decode(data, cls, encoding=enc, attachment=wire.header(1, data))
        else:
            _decode(data, cls, enc)


@pytest.mark.parametrize("cls", TYPES, ids=IDS)
def test_another_type_on_the_key_is_refused(cls: type[m.Message]) -> None:
    other = TYPES[(TYPES.index(cls) + 1) % len(TYPES)]
    payload, enc = wire.encode(sample(other))
    with pytest.raises(m.DecodeError) as info:
        wire.decode(payload, cls, encoding=enc, attachment=wire.header(1, payload))
    assert info.value.kind == "type"
    _decode(payload, cls, wire.encoding_of(cls))  # the same bytes, claimed to be the key's type


@SETTINGS
@given(data=st.binary(max_size=64))
def test_a_random_header_is_refused(data: bytes) -> None:
    payload, _ = wire.encode(sample(m.BaseCommand))
    try:
        seq = wire.read_header(data, payload)
    except m.DecodeError as exc:
        assert exc.kind in ("header", "checksum")
    else:  # a random header that happens to carry the right CRC: then it is a header
        assert seq >= 0

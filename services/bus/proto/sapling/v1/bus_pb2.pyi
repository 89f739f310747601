from google.protobuf import timestamp_pb2 as _timestamp_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Iterable as _Iterable, Mapping as _Mapping, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Header(_message.Message):
    __slots__ = ("seq", "crc32")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    CRC32_FIELD_NUMBER: _ClassVar[int]
    seq: int
    crc32: int
    def __init__(self, seq: _Optional[int] = ..., crc32: _Optional[int] = ...) -> None: ...

class Clock(_message.Message):
    __slots__ = ("timestamp", "speed")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SPEED_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    speed: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., speed: _Optional[float] = ...) -> None: ...

class PaceHold(_message.Message):
    __slots__ = ("timestamp", "lead_s")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    LEAD_S_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    lead_s: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., lead_s: _Optional[float] = ...) -> None: ...

class BaseCommand(_message.Message):
    __slots__ = ("timestamp", "vx", "vy", "wz")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    VX_FIELD_NUMBER: _ClassVar[int]
    VY_FIELD_NUMBER: _ClassVar[int]
    WZ_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    vx: float
    vy: float
    wz: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., vx: _Optional[float] = ..., vy: _Optional[float] = ..., wz: _Optional[float] = ...) -> None: ...

class ArmTrajectory(_message.Message):
    __slots__ = ("timestamp", "dof", "t", "q", "qd")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    DOF_FIELD_NUMBER: _ClassVar[int]
    T_FIELD_NUMBER: _ClassVar[int]
    Q_FIELD_NUMBER: _ClassVar[int]
    QD_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    dof: int
    t: _containers.RepeatedScalarFieldContainer[float]
    q: _containers.RepeatedScalarFieldContainer[float]
    qd: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., dof: _Optional[int] = ..., t: _Optional[_Iterable[float]] = ..., q: _Optional[_Iterable[float]] = ..., qd: _Optional[_Iterable[float]] = ...) -> None: ...

class ArmStatus(_message.Message):
    __slots__ = ("timestamp", "state", "trajectory_seq", "duration_s", "tracking_error_max_rad", "tracking_error_rms_rad", "final_error_rad")
    class State(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        STATE_UNSPECIFIED: _ClassVar[ArmStatus.State]
        EXECUTING: _ClassVar[ArmStatus.State]
        DONE: _ClassVar[ArmStatus.State]
    STATE_UNSPECIFIED: ArmStatus.State
    EXECUTING: ArmStatus.State
    DONE: ArmStatus.State
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_SEQ_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    TRACKING_ERROR_MAX_RAD_FIELD_NUMBER: _ClassVar[int]
    TRACKING_ERROR_RMS_RAD_FIELD_NUMBER: _ClassVar[int]
    FINAL_ERROR_RAD_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    state: ArmStatus.State
    trajectory_seq: int
    duration_s: float
    tracking_error_max_rad: float
    tracking_error_rms_rad: float
    final_error_rad: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., state: _Optional[_Union[ArmStatus.State, str]] = ..., trajectory_seq: _Optional[int] = ..., duration_s: _Optional[float] = ..., tracking_error_max_rad: _Optional[float] = ..., tracking_error_rms_rad: _Optional[float] = ..., final_error_rad: _Optional[float] = ...) -> None: ...

class Collision(_message.Message):
    __slots__ = ("timestamp", "count", "bodies", "x", "y", "kind")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    BODIES_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    count: int
    bodies: str
    x: float
    y: float
    kind: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., count: _Optional[int] = ..., bodies: _Optional[str] = ..., x: _Optional[float] = ..., y: _Optional[float] = ..., kind: _Optional[str] = ...) -> None: ...

class GridUpdate(_message.Message):
    __slots__ = ("timestamp", "resolution", "origin_x", "origin_y", "width", "height", "row0", "col0", "rows", "cols", "data")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    RESOLUTION_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_X_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_Y_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    ROW0_FIELD_NUMBER: _ClassVar[int]
    COL0_FIELD_NUMBER: _ClassVar[int]
    ROWS_FIELD_NUMBER: _ClassVar[int]
    COLS_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    resolution: float
    origin_x: float
    origin_y: float
    width: int
    height: int
    row0: int
    col0: int
    rows: int
    cols: int
    data: bytes
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., resolution: _Optional[float] = ..., origin_x: _Optional[float] = ..., origin_y: _Optional[float] = ..., width: _Optional[int] = ..., height: _Optional[int] = ..., row0: _Optional[int] = ..., col0: _Optional[int] = ..., rows: _Optional[int] = ..., cols: _Optional[int] = ..., data: _Optional[bytes] = ...) -> None: ...

class TreeEdges(_message.Message):
    __slots__ = ("timestamp", "dim", "segments")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    DIM_FIELD_NUMBER: _ClassVar[int]
    SEGMENTS_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    dim: int
    segments: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., dim: _Optional[int] = ..., segments: _Optional[_Iterable[float]] = ...) -> None: ...

class NavStatus(_message.Message):
    __slots__ = ("timestamp", "state", "path_seq", "reason")
    class State(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        STATE_UNSPECIFIED: _ClassVar[NavStatus.State]
        IDLE: _ClassVar[NavStatus.State]
        FOLLOWING: _ClassVar[NavStatus.State]
        REACHED: _ClassVar[NavStatus.State]
        BLOCKED: _ClassVar[NavStatus.State]
    STATE_UNSPECIFIED: NavStatus.State
    IDLE: NavStatus.State
    FOLLOWING: NavStatus.State
    REACHED: NavStatus.State
    BLOCKED: NavStatus.State
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    PATH_SEQ_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    state: NavStatus.State
    path_seq: int
    reason: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., state: _Optional[_Union[NavStatus.State, str]] = ..., path_seq: _Optional[int] = ..., reason: _Optional[str] = ...) -> None: ...

class PlanRequest(_message.Message):
    __slots__ = ("timestamp", "start_x", "start_y", "goal_x", "goal_y", "planner", "time_limit", "map_stamp_ns", "inflation", "robot", "repair")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    START_X_FIELD_NUMBER: _ClassVar[int]
    START_Y_FIELD_NUMBER: _ClassVar[int]
    GOAL_X_FIELD_NUMBER: _ClassVar[int]
    GOAL_Y_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    TIME_LIMIT_FIELD_NUMBER: _ClassVar[int]
    MAP_STAMP_NS_FIELD_NUMBER: _ClassVar[int]
    INFLATION_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    REPAIR_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    start_x: float
    start_y: float
    goal_x: float
    goal_y: float
    planner: str
    time_limit: float
    map_stamp_ns: int
    inflation: float
    robot: str
    repair: bool
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., start_x: _Optional[float] = ..., start_y: _Optional[float] = ..., goal_x: _Optional[float] = ..., goal_y: _Optional[float] = ..., planner: _Optional[str] = ..., time_limit: _Optional[float] = ..., map_stamp_ns: _Optional[int] = ..., inflation: _Optional[float] = ..., robot: _Optional[str] = ..., repair: bool = ...) -> None: ...

class PlanReply(_message.Message):
    __slots__ = ("timestamp", "planner", "length", "raw_length", "plan_time_s", "path", "repaired", "fresh_plan_time_s")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    LENGTH_FIELD_NUMBER: _ClassVar[int]
    RAW_LENGTH_FIELD_NUMBER: _ClassVar[int]
    PLAN_TIME_S_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    REPAIRED_FIELD_NUMBER: _ClassVar[int]
    FRESH_PLAN_TIME_S_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    planner: str
    length: float
    raw_length: float
    plan_time_s: float
    path: _containers.RepeatedScalarFieldContainer[float]
    repaired: bool
    fresh_plan_time_s: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., planner: _Optional[str] = ..., length: _Optional[float] = ..., raw_length: _Optional[float] = ..., plan_time_s: _Optional[float] = ..., path: _Optional[_Iterable[float]] = ..., repaired: bool = ..., fresh_plan_time_s: _Optional[float] = ...) -> None: ...

class MapRequest(_message.Message):
    __slots__ = ("timestamp",)
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ...) -> None: ...

class ArmPlanRequest(_message.Message):
    __slots__ = ("timestamp", "scene", "scene_json", "planner", "retime", "seed", "execute", "from_q")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SCENE_FIELD_NUMBER: _ClassVar[int]
    SCENE_JSON_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    RETIME_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    EXECUTE_FIELD_NUMBER: _ClassVar[int]
    FROM_Q_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    scene: str
    scene_json: str
    planner: str
    retime: str
    seed: int
    execute: bool
    from_q: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., scene: _Optional[str] = ..., scene_json: _Optional[str] = ..., planner: _Optional[str] = ..., retime: _Optional[str] = ..., seed: _Optional[int] = ..., execute: bool = ..., from_q: _Optional[_Iterable[float]] = ...) -> None: ...

class ArmPlanReply(_message.Message):
    __slots__ = ("timestamp", "planner", "retime", "plan_time_s", "duration_s", "min_clearance_m", "dof", "ik_s", "search_s", "smooth_s", "retime_s", "task_waypoints_raw", "task_waypoints", "joint_waypoints", "t", "q", "qd", "qdd", "executing_seq", "approach_planner", "approach_plan_time_s", "approach_duration_s")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    PLANNER_FIELD_NUMBER: _ClassVar[int]
    RETIME_FIELD_NUMBER: _ClassVar[int]
    PLAN_TIME_S_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    DOF_FIELD_NUMBER: _ClassVar[int]
    IK_S_FIELD_NUMBER: _ClassVar[int]
    SEARCH_S_FIELD_NUMBER: _ClassVar[int]
    SMOOTH_S_FIELD_NUMBER: _ClassVar[int]
    RETIME_S_FIELD_NUMBER: _ClassVar[int]
    TASK_WAYPOINTS_RAW_FIELD_NUMBER: _ClassVar[int]
    TASK_WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    JOINT_WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    T_FIELD_NUMBER: _ClassVar[int]
    Q_FIELD_NUMBER: _ClassVar[int]
    QD_FIELD_NUMBER: _ClassVar[int]
    QDD_FIELD_NUMBER: _ClassVar[int]
    EXECUTING_SEQ_FIELD_NUMBER: _ClassVar[int]
    APPROACH_PLANNER_FIELD_NUMBER: _ClassVar[int]
    APPROACH_PLAN_TIME_S_FIELD_NUMBER: _ClassVar[int]
    APPROACH_DURATION_S_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    planner: str
    retime: str
    plan_time_s: float
    duration_s: float
    min_clearance_m: float
    dof: int
    ik_s: float
    search_s: float
    smooth_s: float
    retime_s: float
    task_waypoints_raw: _containers.RepeatedScalarFieldContainer[float]
    task_waypoints: _containers.RepeatedScalarFieldContainer[float]
    joint_waypoints: _containers.RepeatedScalarFieldContainer[float]
    t: _containers.RepeatedScalarFieldContainer[float]
    q: _containers.RepeatedScalarFieldContainer[float]
    qd: _containers.RepeatedScalarFieldContainer[float]
    qdd: _containers.RepeatedScalarFieldContainer[float]
    executing_seq: int
    approach_planner: str
    approach_plan_time_s: float
    approach_duration_s: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., planner: _Optional[str] = ..., retime: _Optional[str] = ..., plan_time_s: _Optional[float] = ..., duration_s: _Optional[float] = ..., min_clearance_m: _Optional[float] = ..., dof: _Optional[int] = ..., ik_s: _Optional[float] = ..., search_s: _Optional[float] = ..., smooth_s: _Optional[float] = ..., retime_s: _Optional[float] = ..., task_waypoints_raw: _Optional[_Iterable[float]] = ..., task_waypoints: _Optional[_Iterable[float]] = ..., joint_waypoints: _Optional[_Iterable[float]] = ..., t: _Optional[_Iterable[float]] = ..., q: _Optional[_Iterable[float]] = ..., qd: _Optional[_Iterable[float]] = ..., qdd: _Optional[_Iterable[float]] = ..., executing_seq: _Optional[int] = ..., approach_planner: _Optional[str] = ..., approach_plan_time_s: _Optional[float] = ..., approach_duration_s: _Optional[float] = ...) -> None: ...

class RunState(_message.Message):
    __slots__ = ("timestamp", "state")
    class State(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        STATE_UNSPECIFIED: _ClassVar[RunState.State]
        STARTING: _ClassVar[RunState.State]
        RUNNING: _ClassVar[RunState.State]
        STOPPING: _ClassVar[RunState.State]
    STATE_UNSPECIFIED: RunState.State
    STARTING: RunState.State
    RUNNING: RunState.State
    STOPPING: RunState.State
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    state: RunState.State
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., state: _Optional[_Union[RunState.State, str]] = ...) -> None: ...

class Progress(_message.Message):
    __slots__ = ("timestamp", "phase", "coverage", "goals_reached", "goals_assigned", "plan_requests", "plan_failures", "distance_m", "detail")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    COVERAGE_FIELD_NUMBER: _ClassVar[int]
    GOALS_REACHED_FIELD_NUMBER: _ClassVar[int]
    GOALS_ASSIGNED_FIELD_NUMBER: _ClassVar[int]
    PLAN_REQUESTS_FIELD_NUMBER: _ClassVar[int]
    PLAN_FAILURES_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    phase: str
    coverage: float
    goals_reached: int
    goals_assigned: int
    plan_requests: int
    plan_failures: int
    distance_m: float
    detail: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., phase: _Optional[str] = ..., coverage: _Optional[float] = ..., goals_reached: _Optional[int] = ..., goals_assigned: _Optional[int] = ..., plan_requests: _Optional[int] = ..., plan_failures: _Optional[int] = ..., distance_m: _Optional[float] = ..., detail: _Optional[str] = ...) -> None: ...

class ErrorReply(_message.Message):
    __slots__ = ("timestamp", "reason")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    reason: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., reason: _Optional[str] = ...) -> None: ...

class ServiceStats(_message.Message):
    __slots__ = ("timestamp", "service", "instance", "impl", "pid", "cpu_s", "rate_in", "rate_out", "timings_ms", "rejected", "handler_errors", "dropped")
    class RateInEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    class RateOutEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    class TimingsMsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    class RejectedEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_FIELD_NUMBER: _ClassVar[int]
    IMPL_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    CPU_S_FIELD_NUMBER: _ClassVar[int]
    RATE_IN_FIELD_NUMBER: _ClassVar[int]
    RATE_OUT_FIELD_NUMBER: _ClassVar[int]
    TIMINGS_MS_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    HANDLER_ERRORS_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    service: str
    instance: str
    impl: str
    pid: int
    cpu_s: float
    rate_in: _containers.ScalarMap[str, float]
    rate_out: _containers.ScalarMap[str, float]
    timings_ms: _containers.ScalarMap[str, float]
    rejected: _containers.ScalarMap[str, int]
    handler_errors: int
    dropped: int
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., service: _Optional[str] = ..., instance: _Optional[str] = ..., impl: _Optional[str] = ..., pid: _Optional[int] = ..., cpu_s: _Optional[float] = ..., rate_in: _Optional[_Mapping[str, float]] = ..., rate_out: _Optional[_Mapping[str, float]] = ..., timings_ms: _Optional[_Mapping[str, float]] = ..., rejected: _Optional[_Mapping[str, int]] = ..., handler_errors: _Optional[int] = ..., dropped: _Optional[int] = ...) -> None: ...

class Heartbeat(_message.Message):
    __slots__ = ("timestamp", "service", "instance", "pid", "state", "reason", "handled", "last_handled_stamp_ns", "rejected", "handler_errors", "wall_ns")
    class State(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        STATE_UNSPECIFIED: _ClassVar[Heartbeat.State]
        OK: _ClassVar[Heartbeat.State]
        UNHEALTHY: _ClassVar[Heartbeat.State]
        FAILING: _ClassVar[Heartbeat.State]
    STATE_UNSPECIFIED: Heartbeat.State
    OK: Heartbeat.State
    UNHEALTHY: Heartbeat.State
    FAILING: Heartbeat.State
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    HANDLED_FIELD_NUMBER: _ClassVar[int]
    LAST_HANDLED_STAMP_NS_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    HANDLER_ERRORS_FIELD_NUMBER: _ClassVar[int]
    WALL_NS_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    service: str
    instance: str
    pid: int
    state: Heartbeat.State
    reason: str
    handled: int
    last_handled_stamp_ns: int
    rejected: int
    handler_errors: int
    wall_ns: int
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., service: _Optional[str] = ..., instance: _Optional[str] = ..., pid: _Optional[int] = ..., state: _Optional[_Union[Heartbeat.State, str]] = ..., reason: _Optional[str] = ..., handled: _Optional[int] = ..., last_handled_stamp_ns: _Optional[int] = ..., rejected: _Optional[int] = ..., handler_errors: _Optional[int] = ..., wall_ns: _Optional[int] = ...) -> None: ...

class RecordingStatus(_message.Message):
    __slots__ = ("timestamp", "state", "reason", "last_written_stamp_ns", "written", "rejected", "dropped", "write_errors", "segments", "directory")
    class State(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        STATE_UNSPECIFIED: _ClassVar[RecordingStatus.State]
        RECORDING: _ClassVar[RecordingStatus.State]
        TRUNCATED: _ClassVar[RecordingStatus.State]
        CLOSED: _ClassVar[RecordingStatus.State]
    STATE_UNSPECIFIED: RecordingStatus.State
    RECORDING: RecordingStatus.State
    TRUNCATED: RecordingStatus.State
    CLOSED: RecordingStatus.State
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    LAST_WRITTEN_STAMP_NS_FIELD_NUMBER: _ClassVar[int]
    WRITTEN_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    WRITE_ERRORS_FIELD_NUMBER: _ClassVar[int]
    SEGMENTS_FIELD_NUMBER: _ClassVar[int]
    DIRECTORY_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    state: RecordingStatus.State
    reason: str
    last_written_stamp_ns: int
    written: int
    rejected: int
    dropped: int
    write_errors: int
    segments: int
    directory: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., state: _Optional[_Union[RecordingStatus.State, str]] = ..., reason: _Optional[str] = ..., last_written_stamp_ns: _Optional[int] = ..., written: _Optional[int] = ..., rejected: _Optional[int] = ..., dropped: _Optional[int] = ..., write_errors: _Optional[int] = ..., segments: _Optional[int] = ..., directory: _Optional[str] = ...) -> None: ...

class StatusRequest(_message.Message):
    __slots__ = ("timestamp",)
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ...) -> None: ...

class ServiceStatus(_message.Message):
    __slots__ = ("name", "state", "pid", "restarts", "swaps", "uptime_s", "exit_code", "last_reason", "impl", "instance", "cpu_s", "rejected", "handler_errors", "health", "heartbeat_age_s", "host", "rate_out_hz", "handled")
    NAME_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    RESTARTS_FIELD_NUMBER: _ClassVar[int]
    SWAPS_FIELD_NUMBER: _ClassVar[int]
    UPTIME_S_FIELD_NUMBER: _ClassVar[int]
    EXIT_CODE_FIELD_NUMBER: _ClassVar[int]
    LAST_REASON_FIELD_NUMBER: _ClassVar[int]
    IMPL_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_FIELD_NUMBER: _ClassVar[int]
    CPU_S_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    HANDLER_ERRORS_FIELD_NUMBER: _ClassVar[int]
    HEALTH_FIELD_NUMBER: _ClassVar[int]
    HEARTBEAT_AGE_S_FIELD_NUMBER: _ClassVar[int]
    HOST_FIELD_NUMBER: _ClassVar[int]
    RATE_OUT_HZ_FIELD_NUMBER: _ClassVar[int]
    HANDLED_FIELD_NUMBER: _ClassVar[int]
    name: str
    state: str
    pid: int
    restarts: int
    swaps: int
    uptime_s: float
    exit_code: int
    last_reason: str
    impl: str
    instance: str
    cpu_s: float
    rejected: int
    handler_errors: int
    health: str
    heartbeat_age_s: float
    host: str
    rate_out_hz: float
    handled: int
    def __init__(self, name: _Optional[str] = ..., state: _Optional[str] = ..., pid: _Optional[int] = ..., restarts: _Optional[int] = ..., swaps: _Optional[int] = ..., uptime_s: _Optional[float] = ..., exit_code: _Optional[int] = ..., last_reason: _Optional[str] = ..., impl: _Optional[str] = ..., instance: _Optional[str] = ..., cpu_s: _Optional[float] = ..., rejected: _Optional[int] = ..., handler_errors: _Optional[int] = ..., health: _Optional[str] = ..., heartbeat_age_s: _Optional[float] = ..., host: _Optional[str] = ..., rate_out_hz: _Optional[float] = ..., handled: _Optional[int] = ...) -> None: ...

class StatusReply(_message.Message):
    __slots__ = ("timestamp", "run", "run_dir", "uptime_s", "services", "recording", "foreign_tokens")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    RUN_FIELD_NUMBER: _ClassVar[int]
    RUN_DIR_FIELD_NUMBER: _ClassVar[int]
    UPTIME_S_FIELD_NUMBER: _ClassVar[int]
    SERVICES_FIELD_NUMBER: _ClassVar[int]
    RECORDING_FIELD_NUMBER: _ClassVar[int]
    FOREIGN_TOKENS_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    run: str
    run_dir: str
    uptime_s: float
    services: _containers.RepeatedCompositeFieldContainer[ServiceStatus]
    recording: str
    foreign_tokens: int
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., run: _Optional[str] = ..., run_dir: _Optional[str] = ..., uptime_s: _Optional[float] = ..., services: _Optional[_Iterable[_Union[ServiceStatus, _Mapping]]] = ..., recording: _Optional[str] = ..., foreign_tokens: _Optional[int] = ...) -> None: ...

class StopRequest(_message.Message):
    __slots__ = ("timestamp", "reason")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    reason: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., reason: _Optional[str] = ...) -> None: ...

class StopReply(_message.Message):
    __slots__ = ("timestamp", "stopping")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    STOPPING_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    stopping: bool
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., stopping: bool = ...) -> None: ...

class SwapRequest(_message.Message):
    __slots__ = ("timestamp", "service", "impl")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    IMPL_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    service: str
    impl: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., service: _Optional[str] = ..., impl: _Optional[str] = ...) -> None: ...

class SwapReply(_message.Message):
    __slots__ = ("timestamp", "service", "impl", "previous", "changed", "pid", "drained", "swap_s")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    IMPL_FIELD_NUMBER: _ClassVar[int]
    PREVIOUS_FIELD_NUMBER: _ClassVar[int]
    CHANGED_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    DRAINED_FIELD_NUMBER: _ClassVar[int]
    SWAP_S_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    service: str
    impl: str
    previous: str
    changed: bool
    pid: int
    drained: bool
    swap_s: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., service: _Optional[str] = ..., impl: _Optional[str] = ..., previous: _Optional[str] = ..., changed: bool = ..., pid: _Optional[int] = ..., drained: bool = ..., swap_s: _Optional[float] = ...) -> None: ...

class AgentStart(_message.Message):
    __slots__ = ("timestamp", "run_id", "handle", "service", "argv", "env", "python", "run_dir", "grace_s")
    class EnvEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    HANDLE_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    ARGV_FIELD_NUMBER: _ClassVar[int]
    ENV_FIELD_NUMBER: _ClassVar[int]
    PYTHON_FIELD_NUMBER: _ClassVar[int]
    RUN_DIR_FIELD_NUMBER: _ClassVar[int]
    GRACE_S_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    run_id: str
    handle: str
    service: str
    argv: _containers.RepeatedScalarFieldContainer[str]
    env: _containers.ScalarMap[str, str]
    python: str
    run_dir: str
    grace_s: float
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., run_id: _Optional[str] = ..., handle: _Optional[str] = ..., service: _Optional[str] = ..., argv: _Optional[_Iterable[str]] = ..., env: _Optional[_Mapping[str, str]] = ..., python: _Optional[str] = ..., run_dir: _Optional[str] = ..., grace_s: _Optional[float] = ...) -> None: ...

class AgentStarted(_message.Message):
    __slots__ = ("timestamp", "handle", "pid", "host")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    HANDLE_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    HOST_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    handle: str
    pid: int
    host: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., handle: _Optional[str] = ..., pid: _Optional[int] = ..., host: _Optional[str] = ...) -> None: ...

class AgentStop(_message.Message):
    __slots__ = ("timestamp", "handle", "kill")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    HANDLE_FIELD_NUMBER: _ClassVar[int]
    KILL_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    handle: str
    kill: bool
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., handle: _Optional[str] = ..., kill: bool = ...) -> None: ...

class AgentStopped(_message.Message):
    __slots__ = ("timestamp", "handle", "exit_code", "known", "killed")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    HANDLE_FIELD_NUMBER: _ClassVar[int]
    EXIT_CODE_FIELD_NUMBER: _ClassVar[int]
    KNOWN_FIELD_NUMBER: _ClassVar[int]
    KILLED_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    handle: str
    exit_code: int
    known: bool
    killed: bool
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., handle: _Optional[str] = ..., exit_code: _Optional[int] = ..., known: bool = ..., killed: bool = ...) -> None: ...

class AgentFilesRequest(_message.Message):
    __slots__ = ("timestamp", "handle", "tail_lines")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    HANDLE_FIELD_NUMBER: _ClassVar[int]
    TAIL_LINES_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    handle: str
    tail_lines: int
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., handle: _Optional[str] = ..., tail_lines: _Optional[int] = ...) -> None: ...

class AgentFiles(_message.Message):
    __slots__ = ("timestamp", "files", "tail")
    class FilesEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: bytes
        def __init__(self, key: _Optional[str] = ..., value: _Optional[bytes] = ...) -> None: ...
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    FILES_FIELD_NUMBER: _ClassVar[int]
    TAIL_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    files: _containers.ScalarMap[str, bytes]
    tail: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., files: _Optional[_Mapping[str, bytes]] = ..., tail: _Optional[str] = ...) -> None: ...

class AgentProcess(_message.Message):
    __slots__ = ("handle", "service", "pid", "exit_code")
    HANDLE_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    EXIT_CODE_FIELD_NUMBER: _ClassVar[int]
    handle: str
    service: str
    pid: int
    exit_code: int
    def __init__(self, handle: _Optional[str] = ..., service: _Optional[str] = ..., pid: _Optional[int] = ..., exit_code: _Optional[int] = ...) -> None: ...

class AgentStatus(_message.Message):
    __slots__ = ("timestamp", "host", "run_id", "processes", "instance")
    TIMESTAMP_FIELD_NUMBER: _ClassVar[int]
    HOST_FIELD_NUMBER: _ClassVar[int]
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    PROCESSES_FIELD_NUMBER: _ClassVar[int]
    INSTANCE_FIELD_NUMBER: _ClassVar[int]
    timestamp: _timestamp_pb2.Timestamp
    host: str
    run_id: str
    processes: _containers.RepeatedCompositeFieldContainer[AgentProcess]
    instance: str
    def __init__(self, timestamp: _Optional[_Union[_timestamp_pb2.Timestamp, _Mapping]] = ..., host: _Optional[str] = ..., run_id: _Optional[str] = ..., processes: _Optional[_Iterable[_Union[AgentProcess, _Mapping]]] = ..., instance: _Optional[str] = ...) -> None: ...

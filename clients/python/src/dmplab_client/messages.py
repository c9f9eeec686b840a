"""The dmplab.v1 messages as Python dataclasses.

``proto/dmplab/v1/dmplab.proto`` is the only definition of the wire. Each message there has a
dataclass here with the same fields (snake_case names, as in the .proto) and, in each field's
metadata, the field number and the protobuf type. ``tests/test_schema.py`` parses the .proto and
fails when a message, a field, a number, a type or an enum value here differs from it, so this
module cannot drift from the contract unnoticed.

Values follow proto3: a field that is absent on the wire has its default (0, ``""``, ``False``,
``[]``, ``None`` for a message). Enum fields hold the value *name* (e.g.
``"MOVEMENT_KIND_DISCRETE"``); the :class:`enum.Enum` classes below name them. ``uint64`` fields
(``version``, ``library_version``) are Python ints (strings in the JSON mapping).

Array layouts (docs/keyspace.md section 3): positions are sample-major
(``positions[j*D + d]``), policy weights are DOF-major (``weights[d*N + i]``). The NumPy helpers
(:meth:`Demonstration.from_arrays`, :meth:`Demonstration.positions_array`,
:meth:`Policy.weights_array`) do the reshaping.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

# ---------------------------------------------------------------------------------------------
# Enums. Declaration order is the protobuf number (0, 1, 2, ...), checked by the schema test.


class MovementKind(str, enum.Enum):
    UNSPECIFIED = "MOVEMENT_KIND_UNSPECIFIED"
    DISCRETE = "MOVEMENT_KIND_DISCRETE"
    PERIODIC = "MOVEMENT_KIND_PERIODIC"


class Variant(str, enum.Enum):
    UNSPECIFIED = "VARIANT_UNSPECIFIED"
    OWN_GOAL = "VARIANT_OWN_GOAL"
    LITERAL_GOAL = "VARIANT_LITERAL_GOAL"
    LOCAL_LINEAR = "VARIANT_LOCAL_LINEAR"


class ExecutionStatus(str, enum.Enum):
    UNSPECIFIED = "EXECUTION_STATUS_UNSPECIFIED"
    COMPLETED = "EXECUTION_STATUS_COMPLETED"
    REJECTED = "EXECUTION_STATUS_REJECTED"
    PREEMPTED = "EXECUTION_STATUS_PREEMPTED"
    ABORTED = "EXECUTION_STATUS_ABORTED"


class ErrorCode(str, enum.Enum):
    UNSPECIFIED = "ERROR_CODE_UNSPECIFIED"
    MALFORMED = "ERROR_CODE_MALFORMED"
    INVALID_ARGUMENT = "ERROR_CODE_INVALID_ARGUMENT"
    UNKNOWN_TASK = "ERROR_CODE_UNKNOWN_TASK"
    OUTSIDE_SUPPORT = "ERROR_CODE_OUTSIDE_SUPPORT"
    INCONSISTENT = "ERROR_CODE_INCONSISTENT"
    DUPLICATE_QUERY = "ERROR_CODE_DUPLICATE_QUERY"
    SINGULAR = "ERROR_CODE_SINGULAR"
    LIBRARY_UNAVAILABLE = "ERROR_CODE_LIBRARY_UNAVAILABLE"
    STORAGE = "ERROR_CODE_STORAGE"
    INTERNAL = "ERROR_CODE_INTERNAL"
    UNSUPPORTED_ENCODING = "ERROR_CODE_UNSUPPORTED_ENCODING"
    UNAVAILABLE = "ERROR_CODE_UNAVAILABLE"


ENUMS = {e.__name__: e for e in (MovementKind, Variant, ExecutionStatus, ErrorCode)}


def enum_names(e: type) -> List[str]:
    """The value names of an enum in protobuf-number order."""
    return [m.value for m in e]


# ---------------------------------------------------------------------------------------------
# Field declarations. `t` is the protobuf type: a scalar name, "enum:<Name>", "message" (with
# `cls`) or "map<string,string>".


def _f(number: int, t: str, repeated: bool = False, cls: Any = None, default: Any = None):
    meta = {"number": number, "type": t, "repeated": repeated, "cls": cls}
    if repeated or t.startswith("map"):
        return field(default_factory=list if repeated else dict, metadata=meta)
    return field(default=default, metadata=meta)


def _double(n):
    return _f(n, "double", default=0.0)


def _doubles(n):
    return _f(n, "double", repeated=True)


def _string(n):
    return _f(n, "string", default="")


def _strings(n):
    return _f(n, "string", repeated=True)


def _uint32(n):
    return _f(n, "uint32", default=0)


def _uint64(n):
    return _f(n, "uint64", default=0)


def _bool(n):
    return _f(n, "bool", default=False)


def _enum(n, e):
    return _f(n, "enum:" + e.__name__, default=list(e)[0].value)


def _message(n, cls_name):
    return _f(n, "message", cls=cls_name, default=None)


def _messages(n, cls_name):
    return _f(n, "message", repeated=True, cls=cls_name)


class Message:
    """Base of every message: JSON helpers (see :mod:`dmplab_client.wire` for the codec)."""

    def to_json(self) -> bytes:
        from . import wire

        return wire.to_json(self)

    def to_dict(self) -> Dict[str, Any]:
        """The proto3 JSON mapping of this message as a dict (camelCase, defaults left out)."""
        from . import wire

        return wire.to_json_value(self)

    @classmethod
    def from_json(cls, data):
        from . import wire

        return wire.from_json(cls, data)


# ---------------------------------------------------------------------------------------------
# Messages, in the order of the .proto.


@dataclass
class Gains(Message):
    alpha_z: float = _double(1)
    beta_z: float = _double(2)
    alpha_x: float = _double(3)


@dataclass
class Demonstration(Message):
    task: str = _string(1)
    id: str = _string(2)
    query: List[float] = _doubles(3)
    dof_names: List[str] = _strings(4)
    kind: str = _enum(5, MovementKind)
    times: List[float] = _doubles(6)
    positions: List[float] = _doubles(7)
    velocities: List[float] = _doubles(8)
    accelerations: List[float] = _doubles(9)
    frequency: float = _double(10)
    phase_offset: float = _double(11)
    extras: List[float] = _doubles(12)
    metadata: Dict[str, str] = _f(13, "map<string,string>")

    @classmethod
    def from_arrays(
        cls,
        id: str,
        query: Sequence[float],
        times: Sequence[float],
        positions,
        *,
        velocities=None,
        accelerations=None,
        dof_names: Sequence[str] = (),
        kind: Optional[str] = None,
        frequency: float = 0.0,
        phase_offset: float = 0.0,
        extras: Sequence[float] = (),
        metadata: Optional[Dict[str, str]] = None,
        task: str = "",
    ) -> "Demonstration":
        """A demonstration from NumPy arrays.

        ``positions`` (and the optional ``velocities``/``accelerations``) have shape ``(T, D)``
        (one row per sample; a 1-D array of length T means one DOF); ``times`` has T entries.
        Leave out velocities and accelerations to let the library derive them.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        demo = cls(
            task=task,
            id=id,
            query=_floats(query),
            dof_names=list(dof_names),
            kind=MovementKind(kind).value if kind is not None else MovementKind.UNSPECIFIED.value,
            times=_floats(times),
            positions=_sample_major(positions, len(times), "positions"),
            frequency=float(frequency),
            phase_offset=float(phase_offset),
            extras=_floats(extras),
            metadata=dict(metadata or {}),
        )
        if velocities is not None:
            demo.velocities = _sample_major(velocities, len(times), "velocities")
        if accelerations is not None:
            demo.accelerations = _sample_major(accelerations, len(times), "accelerations")
        return demo

    @property
    def dofs(self) -> int:
        if self.dof_names:
            return len(self.dof_names)
        return len(self.positions) // max(len(self.times), 1)

    def positions_array(self) -> np.ndarray:
        """Positions as a ``(T, D)`` array."""
        return np.asarray(self.positions, dtype=float).reshape(len(self.times), self.dofs)

    def velocities_array(self) -> Optional[np.ndarray]:
        if not self.velocities:
            return None
        return np.asarray(self.velocities, dtype=float).reshape(len(self.times), self.dofs)

    def accelerations_array(self) -> Optional[np.ndarray]:
        if not self.accelerations:
            return None
        return np.asarray(self.accelerations, dtype=float).reshape(len(self.times), self.dofs)


@dataclass
class TaskConfig(Message):
    kind: str = _enum(1, MovementKind)
    n_basis: int = _uint32(2)
    gains: Optional[Gains] = _message(3, "Gains")
    bandwidth: float = _double(4)
    forgetting: float = _double(5)
    periodic_amplitude: float = _double(6)
    periodic_width_per_basis: float = _double(7)
    dof_names: List[str] = _strings(8)
    extra_names: List[str] = _strings(9)
    query_description: str = _string(10)


@dataclass
class DemonstrationBatch(Message):
    task: str = _string(1)
    demonstrations: List[Demonstration] = _messages(2, "Demonstration")
    config: Optional[TaskConfig] = _message(3, "TaskConfig")
    replace_config: bool = _bool(4)


@dataclass
class DeleteRequest(Message):
    task: str = _string(1)
    ids: List[str] = _strings(2)
    all: bool = _bool(3)


@dataclass
class StoreAck(Message):
    task: str = _string(1)
    version: int = _uint64(2)
    ids: List[str] = _strings(3)


@dataclass
class Error(Message):
    """A wire error (see :class:`dmplab_client.DmplabError`, which carries one)."""

    code: str = _enum(1, ErrorCode)
    message: str = _string(2)
    field: str = _string(3)
    nearest_distance: float = _double(4)
    nearest_example: str = _string(5)


@dataclass
class StoreReply(Message):
    ack: Optional[StoreAck] = _message(1, "StoreAck")
    error: Optional[Error] = _message(2, "Error")


@dataclass
class TaskConfigReply(Message):
    config: Optional[TaskConfig] = _message(1, "TaskConfig")
    error: Optional[Error] = _message(2, "Error")


@dataclass
class TaskSummary(Message):
    task: str = _string(1)
    version: int = _uint64(2)
    examples: int = _uint32(3)
    kind: str = _enum(4, MovementKind)
    dofs: int = _uint32(5)
    query_dim: int = _uint32(6)


@dataclass
class TaskList(Message):
    tasks: List[TaskSummary] = _messages(1, "TaskSummary")


@dataclass
class TaskSnapshot(Message):
    task: str = _string(1)
    version: int = _uint64(2)
    config: Optional[TaskConfig] = _message(3, "TaskConfig")
    demonstrations: List[Demonstration] = _messages(4, "Demonstration")

    def queries(self) -> np.ndarray:
        """The example queries as an ``(M, query_dim)`` array, in the snapshot's order."""
        return np.array([d.query for d in self.demonstrations], dtype=float)


@dataclass
class TaskSnapshotReply(Message):
    snapshot: Optional[TaskSnapshot] = _message(1, "TaskSnapshot")
    error: Optional[Error] = _message(2, "Error")


@dataclass
class TaskChanged(Message):
    task: str = _string(1)
    version: int = _uint64(2)
    deleted: bool = _bool(3)


@dataclass
class QueryOptions(Message):
    variant: str = _enum(1, Variant)
    bandwidth: float = _double(2)
    skip_variance: bool = _bool(3)
    omit_goal_model: bool = _bool(4)


@dataclass
class GeneralizeRequest(Message):
    task: str = _string(1)
    query: List[float] = _doubles(2)
    request_id: str = _string(3)
    robot: str = _string(4)
    options: Optional[QueryOptions] = _message(5, "QueryOptions")


@dataclass
class ExampleWeight(Message):
    id: str = _string(1)
    weight: float = _double(2)


@dataclass
class Provenance(Message):
    library_version: int = _uint64(1)
    used: List[ExampleWeight] = _messages(2, "ExampleWeight")
    goal_variance: List[float] = _doubles(3)
    timing_variance: float = _double(4)
    extras_variance: List[float] = _doubles(5)
    inside_hull: bool = _bool(6)
    compute_time_us: float = _double(7)
    variant: str = _enum(8, Variant)
    bandwidth: float = _double(9)
    generalizer: str = _string(10)


@dataclass
class GpOutput(Message):
    log_signal_sd: float = _double(1)
    log_length_scales: List[float] = _doubles(2)
    log_noise_sd: float = _double(3)
    weights: List[float] = _doubles(4)
    output_mean: float = _double(5)


@dataclass
class GoalModel(Message):
    query_dim: int = _uint32(1)
    training_queries: List[float] = _doubles(2)
    goals: List[GpOutput] = _messages(3, "GpOutput")

    def goal(self, query: Sequence[float]) -> np.ndarray:
        """The GPR mean of every goal DOF at ``query`` (eq 17; docs/keyspace.md section 6)."""
        q = np.asarray(query, dtype=float).reshape(-1)
        if self.query_dim == 0 or q.shape[0] != self.query_dim:
            raise ValueError(f"the query must have {self.query_dim} values, got {q.shape[0]}")
        if not np.all(np.isfinite(q)):
            raise ValueError("the query must be finite")
        train = np.asarray(self.training_queries, dtype=float).reshape(-1, self.query_dim)
        diff2 = (q[None, :] - train) ** 2  # (M, dim)
        out = np.empty(len(self.goals))
        for d, o in enumerate(self.goals):
            inv_l2 = np.exp(-2.0 * np.asarray(o.log_length_scales, dtype=float))
            k = np.exp(2.0 * o.log_signal_sd) * np.exp(-0.5 * diff2 @ inv_l2)
            out[d] = o.output_mean + float(np.dot(np.asarray(o.weights, dtype=float), k))
        return out


@dataclass
class Policy(Message):
    task: str = _string(1)
    request_id: str = _string(2)
    robot: str = _string(3)
    query: List[float] = _doubles(4)
    kind: str = _enum(5, MovementKind)
    gains: Optional[Gains] = _message(6, "Gains")
    centers: List[float] = _doubles(7)
    widths: List[float] = _doubles(8)
    amplitude: float = _double(9)
    dof_names: List[str] = _strings(10)
    weights: List[float] = _doubles(11)
    goal: List[float] = _doubles(12)
    tau: float = _double(13)
    omega: float = _double(14)
    phi0: float = _double(15)
    y0: List[float] = _doubles(16)
    extras: List[float] = _doubles(17)
    extra_names: List[str] = _strings(18)
    provenance: Optional[Provenance] = _message(19, "Provenance")
    goal_model: Optional[GoalModel] = _message(20, "GoalModel")

    @property
    def dofs(self) -> int:
        return len(self.goal)

    @property
    def n_basis(self) -> int:
        return len(self.centers)

    def weights_array(self) -> np.ndarray:
        """Shape weights as a ``(D, N)`` array (the wire is DOF-major)."""
        return np.asarray(self.weights, dtype=float).reshape(self.dofs, self.n_basis)

    def to_dmp(self):
        """The NumPy DMP of this policy (:class:`dmplab_client.dmp.DiscreteDmp` or
        :class:`~dmplab_client.dmp.PeriodicDmp`)."""
        from .dmp import from_policy

        return from_policy(self)

    def rollout(self, **kwargs):
        """Integrates this policy locally; see :meth:`dmplab_client.dmp.DiscreteDmp.rollout`."""
        return self.to_dmp().rollout(**kwargs)


@dataclass
class GeneralizeReply(Message):
    request_id: str = _string(1)
    policy: Optional[Policy] = _message(2, "Policy")
    error: Optional[Error] = _message(3, "Error")


@dataclass
class TargetUpdate(Message):
    robot: str = _string(1)
    time: float = _double(2)
    query: List[float] = _doubles(3)
    true_position: List[float] = _doubles(4)


@dataclass
class ExecutionFeedback(Message):
    robot: str = _string(1)
    request_id: str = _string(2)
    time: float = _double(3)
    phase: float = _double(4)
    joint_positions: List[float] = _doubles(5)
    end_effector: List[float] = _doubles(6)


@dataclass
class LimitEvent(Message):
    joint: str = _string(1)
    limit: str = _string(2)
    value: float = _double(3)
    bound: float = _double(4)
    time: float = _double(5)


@dataclass
class ExecutionReport(Message):
    robot: str = _string(1)
    request_id: str = _string(2)
    status: str = _enum(3, ExecutionStatus)
    duration: float = _double(4)
    final_joints: List[float] = _doubles(5)
    final_end_effector: List[float] = _doubles(6)
    cartesian_error: float = _double(7)
    limit_events: List[LimitEvent] = _messages(8, "LimitEvent")
    landing: List[float] = _doubles(9)
    miss: float = _double(10)
    message: str = _string(11)
    error: Optional[Error] = _message(12, "Error")
    task: str = _string(13)
    joint_error: float = _double(14)
    target: List[float] = _doubles(15)
    start_latency: float = _double(16)
    regeneralizations: int = _uint32(17)
    regeneralize_time_us: float = _double(18)


#: Every message class by its .proto name.
MESSAGES = {
    c.__name__: c
    for c in (
        Gains,
        Demonstration,
        DemonstrationBatch,
        DeleteRequest,
        StoreAck,
        StoreReply,
        TaskConfig,
        TaskConfigReply,
        TaskSummary,
        TaskList,
        TaskSnapshot,
        TaskSnapshotReply,
        TaskChanged,
        QueryOptions,
        GeneralizeRequest,
        ExampleWeight,
        Provenance,
        GpOutput,
        GoalModel,
        Policy,
        GeneralizeReply,
        TargetUpdate,
        ExecutionFeedback,
        LimitEvent,
        ExecutionReport,
        Error,
    )
}


def message_fields(cls) -> List[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if "number" in f.metadata]


def _floats(values) -> List[float]:
    return [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]


def _sample_major(values, samples: int, name: str) -> List[float]:
    a = np.asarray(values, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    if a.ndim != 2 or a.shape[0] != samples:
        raise ValueError(f"{name} must have shape (T={samples}, D), got {np.shape(values)}")
    return [float(v) for v in a.reshape(-1)]  # row-major = sample-major


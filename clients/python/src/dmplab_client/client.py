"""A small typed client of the dmplab services over Zenoh (docs/python.md).

Every request is a Zenoh ``get`` with a timeout, so bad input or a missing service never hangs:
when nothing answers in time the client raises :class:`DmplabError` with
``ERROR_CODE_UNAVAILABLE``. Requests go out in the proto3 JSON mapping and the services answer
in kind; anything received is decoded from JSON or protobuf, whichever it is.
"""

from __future__ import annotations

import itertools
import logging
import os
import queue
import threading
import time as _time
from typing import Iterable, Iterator, List, Optional, Sequence, Type, Union

import zenoh

from . import keys, wire
from . import messages as m
from .enums import ErrorCode, Variant
from .errors import DmplabError
from .session import DEFAULT_ENDPOINT, config as _config

log = logging.getLogger("dmplab_client")

#: Default time a request waits for its answer (s), as the Rust client.
DEFAULT_TIMEOUT = 10.0

_counter = itertools.count()


def new_request_id(prefix: str = "py") -> str:
    """A request id unique to this process: ``py-<pid>-<n>-<ms>``."""
    return f"{prefix}-{os.getpid()}-{next(_counter)}-{int(_time.time() * 1000) % 10**9}"


def _encoding_str(encoding) -> str:
    return str(encoding) if encoding is not None else ""


def _options(options, variant, bandwidth, skip_variance, omit_goal_model) -> Optional[m.QueryOptions]:
    if options is not None:
        return options
    if variant is None and not bandwidth and not skip_variance and not omit_goal_model:
        return None
    return m.QueryOptions(
        variant=Variant(variant).value if variant is not None else Variant.UNSPECIFIED.value,
        bandwidth=float(bandwidth or 0.0),
        skip_variance=bool(skip_variance),
        omit_goal_model=bool(omit_goal_model),
    )


def _checked_ids(task: str, request_id: Optional[str]) -> str:
    """Checks the task and the request id (default :func:`new_request_id`) of a put request,
    which the generalizer can answer only on a valid policy key; returns the request id."""
    keys.check_id("task", task)
    return keys.check_id("request_id", request_id or new_request_id())


def _generalize_request(task, query, request_id, options) -> m.GeneralizeRequest:
    return m.GeneralizeRequest(
        task=task,
        query=[float(v) for v in query],
        request_id=request_id or "",
        options=options,
    )


def _request_key(task: str, robot: Optional[str]) -> str:
    """Where a request goes: the robot's execute key when it commands a robot (the robot in the
    key, not in the payload: a plain query naming a robot is refused), else the query key."""
    if robot:
        return keys.robot_execute(keys.check_id("robot", robot), task)
    return keys.generalizer_query(task)


class Subscription:
    """A subscription that decodes every sample into a message.

    With a ``callback`` each message is handed to it (on a Zenoh thread). Without, messages are
    queued: read them with :meth:`recv` or by iterating. Samples that do not decode are logged
    and dropped. Close it (or use ``with``) to undeclare the subscriber.
    """

    def __init__(self, session: "zenoh.Session", key: str, cls: Type[m.Message], callback=None):
        self.key = key
        self.cls = cls
        self._queue: "queue.Queue[m.Message]" = queue.Queue()
        self._callback = callback

        def on_sample(sample):
            try:
                msg = wire.decode(cls, sample.payload.to_bytes(), _encoding_str(sample.encoding))
            except wire.DecodeError as e:
                log.warning("dropping a sample on %s that is not a %s: %s", sample.key_expr, cls.__name__, e)
                return
            if self._callback is not None:
                self._callback(msg)
            else:
                self._queue.put(msg)

        self._subscriber = session.declare_subscriber(key, on_sample)

    def recv(self, timeout: Optional[float] = None) -> Optional[m.Message]:
        """The next message, or ``None`` if none arrived within ``timeout`` seconds."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def drain(self) -> List[m.Message]:
        """Every message received so far and not yet read."""
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def __iter__(self) -> Iterator[m.Message]:
        while True:
            yield self._queue.get()

    def close(self) -> None:
        if self._subscriber is not None:
            self._subscriber.undeclare()
            self._subscriber = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Client:
    """A client on a Zenoh session.

    >>> with Client.connect(["tcp/127.0.0.1:7447"]) as c:   # doctest: +SKIP
    ...     print([t.task for t in c.tasks()])
    """

    def __init__(self, session: "zenoh.Session", timeout: float = DEFAULT_TIMEOUT, *, owns_session: bool = False):
        self.session = session
        self.timeout = float(timeout)
        self._owns_session = owns_session
        self._publishers = {}
        self._lock = threading.Lock()

    @classmethod
    def connect(
        cls,
        connect: Sequence[str] = (DEFAULT_ENDPOINT,),
        *,
        mode: Optional[str] = None,
        listen: Sequence[str] = (),
        config_file: Optional[str] = None,
        multicast_scouting: Optional[bool] = None,
        timeout: float = DEFAULT_TIMEOUT,
    ) -> "Client":
        """Opens a session (see :func:`dmplab_client.session.config`) owned by the client."""
        conf = _config(connect, listen, mode, config_file, multicast_scouting)
        return cls.open(conf, timeout=timeout)

    @classmethod
    def open(cls, conf: "zenoh.Config", timeout: float = DEFAULT_TIMEOUT) -> "Client":
        """Opens a session from a Zenoh configuration; the client closes it in :meth:`close`."""
        return cls(zenoh.open(conf), timeout=timeout, owns_session=True)

    def close(self) -> None:
        for p in self._publishers.values():
            p.undeclare()
        self._publishers.clear()
        if self._owns_session:
            self.session.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- the request/reply round trip ------------------------------------------------------

    def request(
        self,
        key: str,
        request: Union[m.Message, bytes, str, None],
        reply_cls: Type[m.Message],
        *,
        encoding: Optional[str] = None,
        timeout: Optional[float] = None,
    ) -> m.Message:
        """One Zenoh get: sends ``request`` (a message, sent as JSON; or raw bytes or text with
        ``encoding``, default ``application/json``) and decodes the first reply as
        ``reply_cls``. A get without payload asks for a JSON reply (``?format=json``).

        Raises :class:`DmplabError` ``UNAVAILABLE`` if no reply arrives within ``timeout``.
        """
        timeout = self.timeout if timeout is None else float(timeout)
        kwargs = {}
        selector = key
        if request is None:
            selector = f"{key}?format=json"
        else:
            if isinstance(request, str):
                request = request.encode()
            payload = request if isinstance(request, (bytes, bytearray)) else wire.to_json(request)
            kwargs["payload"] = bytes(payload)
            kwargs["encoding"] = zenoh.Encoding(encoding) if encoding else zenoh.Encoding.APPLICATION_JSON
        try:
            replies = self.session.get(selector, timeout=timeout, **kwargs)
        except Exception as e:  # zenoh.ZError
            raise DmplabError.of(ErrorCode.UNAVAILABLE, f"get {key}: {e}") from e
        for reply in replies:
            if reply.ok is not None:
                sample = reply.ok
                try:
                    return wire.decode(reply_cls, sample.payload.to_bytes(), _encoding_str(sample.encoding))
                except wire.DecodeError as e:
                    raise DmplabError.of(ErrorCode.MALFORMED, f"reply on {key}: {e}") from e
            err = reply.err
            text = err.payload.to_bytes().decode("utf-8", "replace") if err is not None else "?"
            raise DmplabError.of(ErrorCode.INTERNAL, f"{key} answered with an error: {text}")
        raise DmplabError.of(ErrorCode.UNAVAILABLE, f"no service answered {key} within {timeout:g} s")

    @staticmethod
    def _result(reply, name: str):
        if reply.error is not None:
            raise DmplabError(reply.error)
        value = getattr(reply, name)
        if value is None:
            raise DmplabError.of(ErrorCode.INTERNAL, f"empty {type(reply).__name__}")
        return value

    # -- library ---------------------------------------------------------------------------

    def tasks(self, timeout: Optional[float] = None) -> List[m.TaskSummary]:
        """Every task with at least one demonstration, sorted by name."""
        return self.request(keys.library_tasks(), None, m.TaskList, timeout=timeout).tasks

    def snapshot(self, task: str, timeout: Optional[float] = None) -> m.TaskSnapshot:
        """A task's config, version and every demonstration (``.../examples``)."""
        keys.check_id("task", task)
        reply = self.request(keys.library_examples(task), None, m.TaskSnapshotReply, timeout=timeout)
        return self._result(reply, "snapshot")

    def config(self, task: str, timeout: Optional[float] = None) -> m.TaskConfig:
        """A task's resolved configuration."""
        keys.check_id("task", task)
        reply = self.request(keys.library_config(task), None, m.TaskConfigReply, timeout=timeout)
        return self._result(reply, "config")

    def set_config(self, task: str, config: m.TaskConfig, timeout: Optional[float] = None) -> m.TaskConfig:
        """Sets a task's configuration (``kind`` is required); returns the resolved one."""
        keys.check_id("task", task)
        reply = self.request(keys.library_config(task), config, m.TaskConfigReply, timeout=timeout)
        return self._result(reply, "config")

    def store(
        self,
        task: str,
        demonstrations: Iterable[m.Demonstration],
        *,
        config: Optional[m.TaskConfig] = None,
        replace_config: bool = False,
        timeout: Optional[float] = None,
    ) -> m.StoreAck:
        """Stores demonstrations atomically (all or nothing); returns the ack with the new
        version. Build demonstrations from NumPy with :meth:`Demonstration.from_arrays`."""
        keys.check_id("task", task)
        batch = m.DemonstrationBatch(
            task=task, demonstrations=list(demonstrations), config=config, replace_config=replace_config
        )
        reply = self.request(keys.library_store(task), batch, m.StoreReply, timeout=timeout)
        return self._result(reply, "ack")

    def delete(
        self, task: str, ids: Sequence[str] = (), *, all: bool = False, timeout: Optional[float] = None
    ) -> m.StoreAck:
        """Deletes demonstrations by id, or the whole task with ``all=True``."""
        keys.check_id("task", task)
        req = m.DeleteRequest(task=task, ids=list(ids), all=all)
        reply = self.request(keys.library_delete(task), req, m.StoreReply, timeout=timeout)
        return self._result(reply, "ack")

    def put_demonstration(self, task: str, demonstration: m.Demonstration) -> None:
        """Publishes one demonstration on ``.../demos/<id>`` (no reply; a rejection arrives on
        ``.../rejected/<id>``, see :meth:`subscribe_rejections`)."""
        keys.check_id("task", task)
        keys.check_id("id", demonstration.id)
        self.session.put(
            keys.library_demo(task, demonstration.id),
            wire.to_json(demonstration),
            encoding=zenoh.Encoding.APPLICATION_JSON,
        )

    def subscribe_rejections(self, task: str, id: str = "*", callback=None) -> Subscription:
        """``Error`` messages for demonstration puts that were not stored."""
        return Subscription(self.session, keys.library_rejected(task, id), m.Error, callback)

    def subscribe_changes(self, task: str = "*", callback=None) -> Subscription:
        """``TaskChanged`` events (always protobuf on the wire; decoded here)."""
        return Subscription(self.session, keys.library_changed(task), m.TaskChanged, callback)

    # -- generalizer -----------------------------------------------------------------------

    # `generalize` and `request_policy` take the same arguments (the request, then the
    # `QueryOptions` shorthand of `_options`); they differ only in how the request travels.

    def generalize(
        self, task: str, query: Sequence[float], *, request_id: Optional[str] = None, robot: Optional[str] = None,
        options: Optional[m.QueryOptions] = None, variant: Optional[str] = None, bandwidth: float = 0.0,
        skip_variance: bool = False, omit_goal_model: bool = False, timeout: Optional[float] = None,
    ) -> m.Policy:
        """Asks the generalizer for the DMP of ``query`` by get. With ``robot`` the request goes
        to ``dmplab/robots/<robot>/execute/<task>`` and the policy is also published on
        ``dmplab/robots/<robot>/trajectory`` (the robot executes it; the routers let only roles
        allowed to command that robot through, e.g. ``operator``). The request id defaults to
        :func:`new_request_id` (robots report under it).

        Raises :class:`DmplabError` with the service's error (``UNKNOWN_TASK``,
        ``INVALID_ARGUMENT``, ``OUTSIDE_SUPPORT``, ...).
        """
        keys.check_id("task", task)
        opts = _options(options, variant, bandwidth, skip_variance, omit_goal_model)
        req = _generalize_request(task, query, request_id or new_request_id(), opts)
        reply = self.request(_request_key(task, robot), req, m.GeneralizeReply, timeout=timeout)
        return self._result(reply, "policy")

    def model_info(self, task: str, timeout: Optional[float] = None) -> m.ModelInfo:
        """How the generalizer built a task's model (``dmplab/generalizer/<task>/model``): the
        bandwidth c in force and how it was chosen (``bandwidth_method``, with the leave-one-out
        ``bandwidth_curve`` when the task leaves c unset), the noise model and the GPR
        hyperparameters per output. Builds the model first if no generalizer has it."""
        keys.check_id("task", task)
        reply = self.request(keys.generalizer_model(task), None, m.ModelInfoReply, timeout=timeout)
        return self._result(reply, "info")

    def publish_request(
        self,
        task: str,
        query: Sequence[float],
        *,
        request_id: Optional[str] = None,
        robot: Optional[str] = None,
        options: Optional[m.QueryOptions] = None,
    ) -> str:
        """Puts a ``GeneralizeRequest`` on the query key, or with ``robot`` on the robot's
        execute key (fire and forget); the generalizer answers on
        ``dmplab/policies/<task>/<request_id>``. Returns the request id."""
        rid = _checked_ids(task, request_id)
        req = _generalize_request(task, query, rid, options)
        self.session.put(_request_key(task, robot), wire.to_json(req), encoding=zenoh.Encoding.APPLICATION_JSON)
        return rid

    def subscribe_policies(self, task: str, request_id: str = "*", callback=None) -> Subscription:
        """``GeneralizeReply`` messages answering put requests."""
        return Subscription(self.session, keys.policy(task, request_id), m.GeneralizeReply, callback)

    def request_policy(
        self, task: str, query: Sequence[float], *, request_id: Optional[str] = None, robot: Optional[str] = None,
        options: Optional[m.QueryOptions] = None, variant: Optional[str] = None, bandwidth: float = 0.0,
        skip_variance: bool = False, omit_goal_model: bool = False, timeout: Optional[float] = None,
    ) -> m.Policy:
        """The pub/sub form of :meth:`generalize`: subscribes to the policy key, puts the
        request, and waits (at most ``timeout``) for the first answer."""
        rid = _checked_ids(task, request_id)
        timeout = self.timeout if timeout is None else float(timeout)
        opts = _options(options, variant, bandwidth, skip_variance, omit_goal_model)
        with self.subscribe_policies(task, rid) as sub:
            self.publish_request(task, query, request_id=rid, robot=robot, options=opts)
            reply = sub.recv(timeout)
        if reply is None:
            raise DmplabError.of(ErrorCode.UNAVAILABLE, f"no generalizer answered request {rid} on {task} within {timeout:g} s")
        return self._result(reply, "policy")

    # -- robots ----------------------------------------------------------------------------

    def subscribe_feedback(self, robot: str, callback=None) -> Subscription:
        """The ``ExecutionFeedback`` stream of a robot (``*`` for every robot)."""
        return Subscription(self.session, keys.robot_feedback(robot), m.ExecutionFeedback, callback)

    def subscribe_reports(self, robot: str, callback=None) -> Subscription:
        """The ``ExecutionReport`` of each request a robot executes."""
        return Subscription(self.session, keys.robot_report(robot), m.ExecutionReport, callback)

    def subscribe_trajectories(self, robot: str, callback=None) -> Subscription:
        """The policies sent to a robot (``dmplab/robots/<robot>/trajectory``)."""
        return Subscription(self.session, keys.robot_trajectory(robot), m.Policy, callback)

    def publish_target(
        self,
        robot: str,
        query: Sequence[float],
        time: Optional[float] = None,
        true_position: Sequence[float] = (),
    ) -> m.TargetUpdate:
        """Publishes a ``TargetUpdate`` (new query values, e.g. a vision estimate) for a robot.
        ``time`` defaults to the wall clock (s since the epoch). ``true_position`` is for
        simulations only: the ground truth the query was estimated from."""
        keys.check_id("robot", robot)
        msg = m.TargetUpdate(
            robot=robot,
            time=_time.time() if time is None else float(time),
            query=[float(v) for v in query],
            true_position=[float(v) for v in true_position],
        )
        key = keys.robot_target(robot)
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self.session.declare_publisher(key, encoding=zenoh.Encoding.APPLICATION_JSON)
                self._publishers[key] = pub
        pub.put(wire.to_json(msg))
        return msg

    # -- coaching (docs/coaching.md) -------------------------------------------------------

    def _coach(self, session: str, verb: str, request, timeout) -> m.CoachReply:
        keys.check_id("session", session)
        reply = self.request(keys.coach(session, verb), request, m.CoachReply, timeout=timeout)
        if reply.error is not None:
            raise DmplabError(reply.error)
        return reply

    def coach_start(self, session: str, start: m.CoachStart, timeout: Optional[float] = None) -> m.CoachStatus:
        """Starts coaching session ``session``; its teacher then sends :meth:`send_teacher_sample`."""
        return self._coach(session, "start", start, timeout).status

    def coach_stop(self, session: str, timeout: Optional[float] = None) -> m.CoachReply:
        """Stops ``session`` and stores its last periods; the reply's ``stored`` is the ack."""
        return self._coach(session, "stop", None, timeout)

    def coach_abort(self, session: str, timeout: Optional[float] = None) -> m.CoachStatus:
        """Ends ``session`` without storing anything."""
        return self._coach(session, "abort", None, timeout).status

    def coach_status(self, session: str, timeout: Optional[float] = None) -> m.CoachStatus:
        return self._coach(session, "status", None, timeout).status

    def subscribe_coach_status(self, session: str, callback=None) -> Subscription:
        """The ``CoachStatus`` stream of a session (10 Hz)."""
        return Subscription(self.session, keys.coach(session, "status"), m.CoachStatus, callback)

    def send_teacher_sample(self, session: str, time: float, positions: Sequence[float], seq: int = 0) -> None:
        """Puts one ``TeacherSample`` (positions in the session's teacher-DOF order)."""
        key = keys.coach(session, "teacher")
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                keys.check_id("session", session)
                pub = self.session.declare_publisher(key, encoding=zenoh.Encoding.APPLICATION_JSON)
                self._publishers[key] = pub
        msg = m.TeacherSample(time=float(time), positions=[float(v) for v in positions], seq=int(seq))
        pub.put(wire.to_json(msg))

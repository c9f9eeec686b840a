"""The key space (docs/keyspace.md section 1), as in ``proto/src/keys.rs``.

Task names, demonstration ids, request ids and robot names each fill one key chunk: 1-128
characters from ``[A-Za-z0-9_.-]``. Most keys are ``dmplab/<service>/<task>/<leaf>`` or
``dmplab/robots/<robot>/<leaf>``; their builders are made by :func:`_task_key` and
:func:`_robot_key` from that layout, the others are written out.
"""

from __future__ import annotations

import re
from typing import Callable

from .enums import ErrorCode
from .errors import DmplabError

ROOT = "dmplab"

_ID = re.compile(r"^[A-Za-z0-9_.\-]{1,128}$")


def is_valid_id(value: str) -> bool:
    return isinstance(value, str) and bool(_ID.match(value))


def check_id(what: str, value: str) -> str:
    """Returns ``value`` if it is a valid identifier, else raises :class:`DmplabError`
    (``ERROR_CODE_INVALID_ARGUMENT`` with ``field`` = ``what``), the code the services use."""
    if not is_valid_id(value):
        raise DmplabError.of(
            ErrorCode.INVALID_ARGUMENT,
            f"{what} {value!r} is not a valid identifier: use 1-128 characters from [A-Za-z0-9_.-]",
            what,
        )
    return value


def _named(build: Callable[[str], str], name: str, pattern: str) -> Callable[[str], str]:
    """Gives a key builder its public name and the key it builds as its docstring."""
    build.__name__ = build.__qualname__ = name
    build.__doc__ = f"``{pattern}``"
    return build


def _task_key(service: str, leaf: str) -> Callable[[str], str]:
    """The builder ``<service>_<leaf>(task)`` of ``dmplab/<service>/<task>/<leaf>``."""

    def build(task: str) -> str:
        return f"{ROOT}/{service}/{task}/{leaf}"

    return _named(build, f"{service}_{leaf}", f"{ROOT}/{service}/<task>/{leaf}")


def _robot_key(leaf: str) -> Callable[[str], str]:
    """The builder ``robot_<leaf>(robot)`` of ``dmplab/robots/<robot>/<leaf>``."""

    def build(robot: str) -> str:
        return f"{ROOT}/robots/{robot}/{leaf}"

    return _named(build, f"robot_{leaf}", f"{ROOT}/robots/<robot>/{leaf}")


def library_tasks() -> str:
    return f"{ROOT}/library/tasks"


def library_demo(task: str, id: str) -> str:
    return f"{ROOT}/library/{task}/demos/{id}"


def library_rejected(task: str, id: str) -> str:
    return f"{ROOT}/library/{task}/rejected/{id}"


library_store = _task_key("library", "store")
library_delete = _task_key("library", "delete")
library_config = _task_key("library", "config")
library_examples = _task_key("library", "examples")
library_changed = _task_key("library", "changed")
generalizer_query = _task_key("generalizer", "query")
generalizer_model = _task_key("generalizer", "model")


def policy(task: str, request_id: str) -> str:
    return f"{ROOT}/policies/{task}/{request_id}"


def policy_invalid_request_id(task: str) -> str:
    return f"{ROOT}/policies/{task}/invalid-request-id"


robot_trajectory = _robot_key("trajectory")
robot_feedback = _robot_key("feedback")
robot_report = _robot_key("report")
robot_target = _robot_key("target")


def robot_execute(robot: str, task: str) -> str:
    """``dmplab/robots/<robot>/execute/<task>``: a request that commands the robot (get or put,
    the same ``GeneralizeRequest`` as a query); the policy also goes to its trajectory key. The
    robot is in the key so that the routers' access control decides who may command it."""
    return f"{ROOT}/robots/{robot}/execute/{task}"


robot_coaching = _robot_key("coaching")


def coach(session: str, verb: str) -> str:
    """``dmplab/coach/<session>/<verb>``: ``start``, ``stop``, ``abort``, ``status`` (gets
    answered with ``CoachReply``; ``status`` is also the status stream) and ``teacher``
    (``TeacherSample`` puts)."""
    return f"{ROOT}/coach/{session}/{verb}"


def alive(service: str = "*", instance: str = "*") -> str:
    return f"{ROOT}/alive/{service}/{instance}"

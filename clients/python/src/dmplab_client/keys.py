"""The key space (docs/keyspace.md section 1), as in ``proto/src/keys.rs``.

Task names, demonstration ids, request ids and robot names each fill one key chunk: 1-128
characters from ``[A-Za-z0-9_.-]``.
"""

from __future__ import annotations

import re

ROOT = "dmplab"

_ID = re.compile(r"^[A-Za-z0-9_.\-]{1,128}$")


def is_valid_id(value: str) -> bool:
    return isinstance(value, str) and bool(_ID.match(value))


def check_id(what: str, value: str) -> str:
    """Returns ``value`` if it is a valid identifier, else raises :class:`DmplabError`
    (``ERROR_CODE_INVALID_ARGUMENT`` with ``field`` = ``what``), the code the services use."""
    if not is_valid_id(value):
        from .errors import DmplabError
        from .messages import ErrorCode

        raise DmplabError.of(
            ErrorCode.INVALID_ARGUMENT,
            f"{what} {value!r} is not a valid identifier: use 1-128 characters from [A-Za-z0-9_.-]",
            what,
        )
    return value


def library_tasks() -> str:
    return f"{ROOT}/library/tasks"


def library_demo(task: str, id: str) -> str:
    return f"{ROOT}/library/{task}/demos/{id}"


def library_rejected(task: str, id: str) -> str:
    return f"{ROOT}/library/{task}/rejected/{id}"


def library_store(task: str) -> str:
    return f"{ROOT}/library/{task}/store"


def library_delete(task: str) -> str:
    return f"{ROOT}/library/{task}/delete"


def library_config(task: str) -> str:
    return f"{ROOT}/library/{task}/config"


def library_examples(task: str) -> str:
    return f"{ROOT}/library/{task}/examples"


def library_changed(task: str) -> str:
    return f"{ROOT}/library/{task}/changed"


def generalizer_query(task: str) -> str:
    return f"{ROOT}/generalizer/{task}/query"


def policy(task: str, request_id: str) -> str:
    return f"{ROOT}/policies/{task}/{request_id}"


def policy_invalid_request_id(task: str) -> str:
    return f"{ROOT}/policies/{task}/invalid-request-id"


def robot_trajectory(robot: str) -> str:
    return f"{ROOT}/robots/{robot}/trajectory"


def robot_feedback(robot: str) -> str:
    return f"{ROOT}/robots/{robot}/feedback"


def robot_report(robot: str) -> str:
    return f"{ROOT}/robots/{robot}/report"


def robot_target(robot: str) -> str:
    return f"{ROOT}/robots/{robot}/target"


def alive(service: str = "*", instance: str = "*") -> str:
    return f"{ROOT}/alive/{service}/{instance}"

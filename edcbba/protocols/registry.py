"""Protocols by name, and the ``name(key=value, ...)`` form a scenario writes them in."""

from __future__ import annotations

import ast
import dataclasses
import re
from typing import Any

from edcbba.protocols.base import Protocol
from edcbba.protocols.cbba import AlwaysSend
from edcbba.protocols.digest import DigestTrickle
from edcbba.protocols.ed_cbba import SendOnChange
from edcbba.protocols.heartbeat import Heartbeat
from edcbba.protocols.stale import SendOnChangeOrStale

__all__ = ["PROTOCOLS", "make_protocol", "parse_protocol", "protocol_parameters"]

#: Every protocol, by the name a scenario gives it.
PROTOCOLS: dict[str, type[Protocol]] = {
    cls.name: cls
    for cls in (AlwaysSend, SendOnChange, SendOnChangeOrStale, Heartbeat, DigestTrickle)
}


def protocol_parameters(name: str) -> dict[str, Any]:
    """The tunable parameters of a protocol and their defaults."""
    return {f.name: f.default for f in dataclasses.fields(PROTOCOLS[name])}


_MAX_TEXT = 1000
_CALL = re.compile(r"^\s*([\w.-]+)\s*(?:\((.*)\))?\s*$")


def parse_protocol(text: str) -> tuple[str, dict[str, Any]]:
    """Split ``"name(key=value, ...)"`` into the name and its parameters.

    A protocol with parameters can then be one value of a sweep, e.g.
    ``ed-cbba-heartbeat(period_rounds=10)``.

    Raises:
        ValueError: if the text is not of that form.
    """
    if not isinstance(text, str) or len(text) > _MAX_TEXT:
        raise ValueError(
            f"a protocol is a string of at most {_MAX_TEXT} characters, got {_short(text, 40)}"
        )
    match = _CALL.match(text)
    if not match:
        raise ValueError(f"protocol {_short(text)}: expected NAME or NAME(key=value, ...)")
    name, args = match.group(1), match.group(2)
    params: dict[str, Any] = {}
    if args and args.strip():
        try:
            call = ast.parse(f"f({args})", mode="eval").body
            assert isinstance(call, ast.Call) and not call.args
            params = _keywords(call)
        except _Refused as exc:
            raise ValueError(str(exc)) from None
        except (SyntaxError, ValueError, AssertionError, TypeError, MemoryError, RecursionError):
            raise ValueError(
                f"protocol {_short(text)}: parameters must be key=value with literal values"
            ) from None
    return name, params


def _keywords(call: ast.Call) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for kw in call.keywords:
        if kw.arg is None:
            raise _Refused("'**' is not allowed in a protocol's parameters; write key=value")
        params[kw.arg] = ast.literal_eval(kw.value)
    return params


class _Refused(Exception):
    """A parameter list of a form the scenario does not accept."""


def _short(value: object, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def make_protocol(text: str, params: dict[str, Any] | None = None) -> Protocol:
    """The protocol ``text`` names, with its parameters (one object for the whole team).

    Args:
        text: a protocol name, optionally with parameters: ``name(key=value, ...)``.
        params: more parameters (those in ``text`` win).

    Raises:
        ValueError: unknown protocol, unknown parameter or bad value, naming it.
    """
    name, inline = parse_protocol(text)
    params = {**(params or {}), **inline}
    if name not in PROTOCOLS:
        raise ValueError(f"protocol {name!r} is unknown; allowed: {', '.join(sorted(PROTOCOLS))}")
    allowed = protocol_parameters(name)
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(
            f"protocol {name!r} has no parameter {unknown[0]!r}; allowed: "
            f"{', '.join(allowed) or 'none'}"
        )
    return PROTOCOLS[name](**params)

"""S-expressions as rcssservermj writes and reads them: `(name value (sub value) ...)`.

Our own small tokenizer, so that gaitgen's venv never imports rcsssmj's server code (it ships for
mujoco 3.5.0; gaitgen runs 4.1.0). A node is a list whose items are atoms (str) or nodes. A
message is a sequence of top-level nodes with nothing between them: `(time (now 1.5))(GS ...)...`.
The server splits atoms on single spaces only, so `format_node` writes exactly one between items;
atoms must not hold whitespace or parentheses (`check_atom`).
"""

from __future__ import annotations

import math
import re
from typing import Union

from gaitgen.errors import UsageError

Node = list[Union[str, "Node"]]

_TOKEN = re.compile(r"\(|\)|[^\s()]+")
_ATOM = re.compile(r"[^\s()]+")


class SExpError(ValueError):
    """Text that is not a sequence of balanced S-expressions."""


def parse(text: str) -> list[Node]:
    """The top-level nodes of a message; an atom outside any node or an unbalanced parenthesis raises."""
    stack: list[Node] = []
    top: list[Node] = []
    for match in _TOKEN.finditer(text):
        token = match.group()
        if token == "(":
            node: Node = []
            if stack:
                stack[-1].append(node)
            else:
                top.append(node)
            stack.append(node)
        elif token == ")":
            if not stack:
                raise SExpError(f"unbalanced ')' at character {match.start()}")
            stack.pop()
        elif stack:
            stack[-1].append(token)
        else:
            raise SExpError(f"atom {token!r} outside any (...) at character {match.start()}")
    if stack:
        raise SExpError("unclosed '(' at the end of the message")
    return top


def atom(value: str | float) -> str:
    """One atom: a number in a form the server's float()/int() reads back exactly, or a checked word."""
    if isinstance(value, bool):
        raise UsageError(f"not a number or a word: {value!r}")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise UsageError(f"not a finite number: {value!r}")
        return repr(value)
    return check_atom(value)


def check_atom(word: str) -> str:
    """A word the server can read as one atom (no whitespace, no parentheses, not empty)."""
    if not isinstance(word, str) or not _ATOM.fullmatch(word):
        raise UsageError(f"{word!r} cannot be sent as one S-expression atom (no spaces or parentheses)")
    return word


def format_node(*items: str | float) -> str:
    """`(a b c)` from atoms (numbers are formatted by `atom`)."""
    return "(" + " ".join(atom(item) for item in items) + ")"


def child(node: Node, name: str) -> Node | None:
    """The first sub-node whose head is `name` (`(GS (t 1) (pm X))`, "pm" -> `['pm', 'X']`)."""
    for item in node:
        if isinstance(item, list) and item and item[0] == name:
            return item
    return None


def floats(node: Node, start: int = 1) -> tuple[float, ...]:
    """The node's atoms from `start` on as floats (`['p', '1', '2', '3']` -> (1.0, 2.0, 3.0))."""
    values = node[start:]
    if not all(isinstance(v, str) for v in values):
        raise SExpError(f"expected numbers in {node!r}")
    try:
        return tuple(float(v) for v in values)  # type: ignore[arg-type]
    except ValueError:
        raise SExpError(f"expected numbers in {node!r}") from None

"""Where a mutant applies: a snippet of code found by its tokens, not by its spelling.

A mutant names a snippet of the source (``anchor``) and what to write instead
(``replacement``). Both source and snippet are cut into tokens (Python: :mod:`tokenize`; C: the
tokens of C99 below) with comments, whitespace, line breaks and indentation dropped, and numbers
and plain string literals written one way (``1e-3`` == ``0.001``, ``'a'`` == ``"a"``). The anchor
must occur exactly ``count`` times as a run of consecutive tokens, optionally only inside one
function (``within``: a Python ``def``/``class`` by qualified name, ``"Class.method"``, or a C
function definition by name). The mutant then replaces the characters from the first to the last
matched token, so a respelt source (reformatted, re-wrapped, commented) still takes the mutant,
while a changed expression makes it "not applied" instead of silently mutating something else.

A Python mutant must still parse and must change the syntax tree; a C mutant must change the
token sequence.
"""

from __future__ import annotations

import ast
import functools
import io
import re
import tokenize
from dataclasses import dataclass

__all__ = ["Token", "NotApplied", "tokens_of", "apply_anchor", "language_of"]


class NotApplied(Exception):
    """The anchor does not occur as required (the code was rewritten): why, in words."""


@dataclass(frozen=True)
class Token:
    """One token: its normalised text and its character span in the source."""

    text: str
    start: int
    end: int


def language_of(file_name: str) -> str:
    """``"python"`` or ``"c"`` by the file's suffix."""
    if file_name.endswith(".py"):
        return "python"
    if file_name.endswith((".c", ".h")):
        return "c"
    raise ValueError(f"no tokenizer for {file_name!r} (Python or C only)")


# ---- Python -------------------------------------------------------------------------------------
_PY_SKIP = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
            tokenize.ENDMARKER, tokenize.ENCODING}


def _python_literal(kind: int, text: str) -> str:
    """A number or a plain string literal in one spelling; anything else as written."""
    if kind not in (tokenize.NUMBER, tokenize.STRING):
        return text
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):  # f-strings, and strings split over tokens
        return text
    if isinstance(value, bool) or not isinstance(value, (int, float, str, bytes)):
        return text
    return repr(value)


def _python_tokens(text: str) -> list[Token]:
    line_starts = [0]
    for line in text.splitlines(keepends=True):
        line_starts.append(line_starts[-1] + len(line))
    out = []
    try:
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type in _PY_SKIP:
                continue
            start = line_starts[tok.start[0] - 1] + tok.start[1]
            end = line_starts[tok.end[0] - 1] + tok.end[1]
            out.append(Token(_python_literal(tok.type, tok.string), start, end))
    except (tokenize.TokenError, IndentationError):
        # an anchor is a snippet: an open bracket at its end, or an indented first line, is no error
        pass
    return out


# ---- C ------------------------------------------------------------------------------------------
_C_TOKEN = re.compile(r"""
    (?P<skip>/\*.*?\*/|//[^\n]*|\s+|\\\n)
  | (?P<string>"(?:\\.|[^"\\\n])*"|'(?:\\.|[^'\\\n])*')
  | (?P<number>0[xX][0-9a-fA-F]+[uUlL]*|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[fFlLuU]*)
  | (?P<name>[A-Za-z_]\w*)
  | (?P<punct>\.\.\.|<<=|>>=|->|\+\+|--|<<|>>|<=|>=|==|!=|&&|\|\||[-+*/%&|^]=|\#\#|[^\s])
""", re.VERBOSE | re.DOTALL)


def _c_number(text: str) -> str:
    core = text.rstrip("fFlLuU")
    suffix = text[len(core):].lower()
    if core.lower().startswith("0x"):
        return str(int(core, 16)) + suffix
    if any(ch in core for ch in ".eE"):
        return repr(float(core)) + suffix
    return str(int(core)) + suffix


def _c_tokens(text: str) -> list[Token]:
    out = []
    pos = 0
    while pos < len(text):
        match = _C_TOKEN.match(text, pos)
        if match is None:  # an unterminated comment or literal: the rest is one token
            out.append(Token(text[pos:], pos, len(text)))
            break
        kind = match.lastgroup
        if kind != "skip":
            word = match.group()
            out.append(Token(_c_number(word) if kind == "number" else word, match.start(), match.end()))
        pos = match.end()
    return out


def tokens_of(text: str, language: str) -> list[Token]:
    """The tokens of ``text`` (``language`` ``"python"`` or ``"c"``), comments and layout dropped."""
    return list(_tokens_cached(text, language))


@functools.lru_cache(maxsize=64)
def _tokens_cached(text: str, language: str) -> tuple[Token, ...]:
    # many mutants anchor in one file: its tokens once
    return tuple(_python_tokens(text) if language == "python" else _c_tokens(text))


@functools.lru_cache(maxsize=64)
def _tree_dump(text: str) -> str:
    return ast.dump(ast.parse(text))


# ---- scopes -------------------------------------------------------------------------------------
def _python_scope(text: str, qualname: str) -> tuple[int, int]:
    """The character span of the ``def``/``class`` named ``qualname`` (``"Class.method"``)."""
    line_starts = [0]
    for line in text.splitlines(keepends=True):
        line_starts.append(line_starts[-1] + len(line))
    found = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if name == qualname:
                    first = min([child.lineno] + [d.lineno for d in child.decorator_list])
                    found.append((line_starts[first - 1], line_starts[child.end_lineno]))  # type: ignore[index]
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(text), "")
    if len(found) != 1:
        raise NotApplied(f"{len(found)} definitions named {qualname!r}, expected 1")
    return found[0]


def _c_scope(tokens: list[Token], function: str) -> tuple[int, int]:
    """The character span of the body of C function ``function`` (its definition, not a prototype)."""
    spans = []
    for i, tok in enumerate(tokens):
        if tok.text != function or i + 1 >= len(tokens) or tokens[i + 1].text != "(":
            continue
        depth, j = 0, i + 1
        while j < len(tokens):  # the parameter list
            depth += {"(": 1, ")": -1}.get(tokens[j].text, 0)
            if depth == 0:
                break
            j += 1
        if j + 1 >= len(tokens) or tokens[j + 1].text != "{":
            continue  # a call or a prototype
        depth, k = 0, j + 1
        while k < len(tokens):
            depth += {"{": 1, "}": -1}.get(tokens[k].text, 0)
            if depth == 0:
                break
            k += 1
        spans.append((tokens[i].start, tokens[min(k, len(tokens) - 1)].end))
    if len(spans) != 1:
        raise NotApplied(f"{len(spans)} definitions of C function {function!r}, expected 1")
    return spans[0]


# ---- applying -----------------------------------------------------------------------------------
def _find(haystack: list[str], needle: list[str]) -> list[int]:
    n = len(needle)
    first = needle[0]
    return [i for i, word in enumerate(haystack) if word == first and haystack[i:i + n] == needle]


def apply_anchor(text: str, language: str, anchor: str, replacement: str, *, count: int = 1,
                 within: str = "") -> str:
    """``text`` with every occurrence of ``anchor`` replaced (see the module docstring).

    Raises :class:`NotApplied` if the anchor does not occur ``count`` times (inside ``within``),
    or if the mutant would not parse (Python) or would not change anything.
    """
    tokens = tokens_of(text, language)
    needle = [t.text for t in tokens_of(anchor, language)]
    if not needle:
        raise NotApplied("empty anchor")
    if [t.text for t in tokens_of(replacement, language)] == needle:
        raise NotApplied("the replacement has the anchor's tokens: the mutant changes nothing")
    lo, hi = 0, len(text)
    if within:
        lo, hi = _python_scope(text, within) if language == "python" else _c_scope(tokens, within)
    scoped = [t for t in tokens if lo <= t.start and t.end <= hi]
    hits = _find([t.text for t in scoped], needle)
    where = f" inside {within!r}" if within else ""
    if len(hits) != count:
        raise NotApplied(f"the anchor occurs {len(hits)} times{where}, expected {count}")
    out = text
    for i in reversed(hits):  # from the end, so that earlier offsets stay valid
        start, end = scoped[i].start, scoped[i + len(needle) - 1].end
        out = out[:start] + replacement + out[end:]
    if language == "python":
        try:
            mutated = ast.parse(out)
        except SyntaxError as exc:
            raise NotApplied(f"the mutant does not parse: {exc}") from None
        if ast.dump(mutated) == _tree_dump(text):
            raise NotApplied("the mutant has the same syntax tree as the source")
    return out

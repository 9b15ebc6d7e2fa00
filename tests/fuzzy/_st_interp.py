"""A small interpreter of the Structured Text subset jumboctl's exporter writes (tests only).

It runs the generated text itself, so a test can compare what a PLC would compute with the
Python engine. Subset: FUNCTION / FUNCTION_BLOCK with VAR_INPUT, VAR_OUTPUT, VAR, VAR CONSTANT
sections; types LREAL, REAL, DINT, INT, LINT, BOOL, ARRAY[lo..hi] OF T and function block
instances; statements :=, IF / ELSIF / ELSE, FOR .. TO .. [BY ..] DO, CASE .. OF (label lists,
ELSE), EXIT, FB calls with named inputs; expressions with IEC 61131-3 precedence (unary - NOT,
* / MOD, + -, comparisons, = <>, AND, XOR, OR), integer division truncating toward zero, MOD with
the sign of the dividend, and the functions MIN, MAX, ABS, EXP, EXPT, SQRT, TRUNC and the
*_TO_* conversions. Anything else raises SyntaxError, so a test cannot pass on text it did not
understand.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

_TOKEN = re.compile(
    r"\s+|\(\*.*?\*\)|//[^\n]*"
    r"|(?P<num>\d+\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+|\d+)"
    r"|(?P<id>[A-Za-z_]\w*)"
    r"|(?P<op>:=|<=|>=|<>|\.\.|[-+*/()\[\],;:=<>.])",
    re.S,
)
_INT_TYPES = {"DINT", "INT", "LINT", "SINT", "UINT", "UDINT", "ULINT"}
_REAL_TYPES = {"LREAL", "REAL"}


def tokenize(text: str) -> list[str]:
    """Tokens of ``text`` (comments and blanks dropped); SyntaxError on anything unknown."""
    out: list[str] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise SyntaxError(f"unexpected {text[pos : pos + 20]!r}")
        pos = m.end()
        tok = m.group("num") or m.group("id") or m.group("op")
        if tok:
            out.append(tok.upper() if m.group("id") else tok)
    return out


@dataclass
class Pou:
    """A parsed FUNCTION or FUNCTION_BLOCK."""

    kind: str
    name: str
    ret: str | None
    #: (section, name, type, initial value)
    decls: list[tuple[str, str, Any, Any]] = field(default_factory=list)
    body: list[Any] = field(default_factory=list)


class _ExitLoopError(Exception):
    """EXIT: leave the innermost FOR loop."""


class Parser:
    """Recursive-descent parser of the subset into nested tuples."""

    def __init__(self, text: str) -> None:
        self.t = tokenize(text)
        self.i = 0

    def peek(self, k: int = 0) -> str | None:
        j = self.i + k
        return self.t[j] if j < len(self.t) else None

    def take(self, want: str | None = None) -> str:
        tok = self.peek()
        if tok is None or (want is not None and tok != want):
            raise SyntaxError(f"expected {want!r}, found {tok!r} at token {self.i}")
        self.i += 1
        return tok

    def pous(self) -> dict[str, Pou]:
        out: dict[str, Pou] = {}
        while self.peek() is not None:
            kind = self.take()
            if kind not in ("FUNCTION", "FUNCTION_BLOCK"):
                raise SyntaxError(f"expected FUNCTION or FUNCTION_BLOCK, found {kind!r}")
            name = self.take()
            ret = None
            if kind == "FUNCTION":
                self.take(":")
                ret = self.take()
            pou = Pou(kind, name, ret)
            while self.peek() in ("VAR_INPUT", "VAR_OUTPUT", "VAR"):
                sec = self.take()
                if sec == "VAR" and self.peek() == "CONSTANT":
                    self.take()
                    sec = "VAR_CONSTANT"
                while self.peek() != "END_VAR":
                    names = [self.take()]
                    while self.peek() == ",":
                        self.take()
                        names.append(self.take())
                    self.take(":")
                    typ = self.type_()
                    init = None
                    if self.peek() == ":=":
                        self.take()
                        init = self.init_()
                    self.take(";")
                    for n in names:  # identifiers are case-insensitive in IEC 61131-3
                        if any(d[1] == n for d in pou.decls) or n == pou.name:
                            raise SyntaxError(f"{name}: {n} declared twice (case-insensitive)")
                        pou.decls.append((sec, n, typ, init))
                self.take("END_VAR")
            end = "END_" + kind
            pou.body = self.stmts({end})
            self.take(end)
            out[name] = pou
        return out

    def type_(self) -> Any:
        if self.peek() == "ARRAY":
            self.take()
            self.take("[")
            lo = self.int_lit()
            self.take("..")
            hi = self.int_lit()
            self.take("]")
            self.take("OF")
            return ("ARRAY", lo, hi, self.type_())
        return self.take()

    def int_lit(self) -> int:
        sign = -1 if self.peek() == "-" else 1
        if sign < 0:
            self.take()
        return sign * int(self.take())

    def init_(self) -> Any:
        if self.peek() == "[":
            self.take()
            vals = [self.expr()]
            while self.peek() == ",":
                self.take()
                vals.append(self.expr())
            self.take("]")
            return ("list", vals)
        return self.expr()

    def stmts(self, ends: set[str]) -> list[Any]:
        out = []
        while self.peek() not in ends:
            if self.peek() is None:
                raise SyntaxError(f"end of text before {sorted(ends)}")
            out.append(self.stmt())
        return out

    def stmt(self) -> Any:
        tok = self.peek()
        if tok == "IF":
            self.take()
            arms = []
            cond = self.expr()
            self.take("THEN")
            arms.append((cond, self.stmts({"ELSIF", "ELSE", "END_IF"})))
            other: list[Any] = []
            while self.peek() == "ELSIF":
                self.take()
                cond = self.expr()
                self.take("THEN")
                arms.append((cond, self.stmts({"ELSIF", "ELSE", "END_IF"})))
            if self.peek() == "ELSE":
                self.take()
                other = self.stmts({"END_IF"})
            self.take("END_IF")
            self.take(";")
            return ("if", arms, other)
        if tok == "FOR":
            self.take()
            var = self.take()
            self.take(":=")
            a = self.expr()
            self.take("TO")
            b = self.expr()
            step = ("num", 1)
            if self.peek() == "BY":
                self.take()
                step = self.expr()
            self.take("DO")
            body = self.stmts({"END_FOR"})
            self.take("END_FOR")
            self.take(";")
            return ("for", var, a, b, step, body)
        if tok == "CASE":
            self.take()
            sel = self.expr()
            self.take("OF")
            branches = []
            other = []
            while self.peek() not in ("END_CASE", "ELSE"):
                labels = [self.int_lit()]
                while self.peek() == ",":
                    self.take()
                    labels.append(self.int_lit())
                self.take(":")
                body = []
                while not self._at_label() and self.peek() not in ("END_CASE", "ELSE"):
                    body.append(self.stmt())
                branches.append((labels, body))
            if self.peek() == "ELSE":
                self.take()
                other = self.stmts({"END_CASE"})
            self.take("END_CASE")
            self.take(";")
            return ("case", sel, branches, other)
        if tok == "EXIT":
            self.take()
            self.take(";")
            return ("exit",)
        target = self.lvalue()
        if self.peek() == "(":  # FB call with named inputs
            self.take()
            args = []
            while self.peek() != ")":
                name = self.take()
                self.take(":=")
                args.append((name, self.expr()))
                if self.peek() == ",":
                    self.take()
            self.take(")")
            self.take(";")
            return ("call", target, args)
        self.take(":=")
        value = self.expr()
        self.take(";")
        return ("set", target, value)

    def _at_label(self) -> bool:
        j = 0
        if self.peek(j) == "-":
            j += 1
        tok = self.peek(j)
        if tok is None or not tok.isdigit():
            return False
        j += 1
        while self.peek(j) == ",":
            j += 2 if self.peek(j + 1) != "-" else 3
        return self.peek(j) == ":"

    def lvalue(self) -> Any:
        node: Any = ("var", self.take())
        while self.peek() in ("[", "."):
            if self.take() == "[":
                idx = self.expr()
                self.take("]")
                node = ("index", node, idx)
            else:
                node = ("member", node, self.take())
        return node

    _BIN: tuple[tuple[str, ...], ...] = (
        ("OR",), ("XOR",), ("AND",), ("=", "<>"), ("<", ">", "<=", ">="), ("+", "-"),
        ("*", "/", "MOD"),
    )  # fmt: skip

    def expr(self, level: int = 0) -> Any:
        if level == len(self._BIN):
            return self.unary()
        left = self.expr(level + 1)
        while self.peek() in self._BIN[level]:
            op = self.take()
            left = ("bin", op, left, self.expr(level + 1))
        return left

    def unary(self) -> Any:
        if self.peek() == "-":
            self.take()
            return ("neg", self.unary())
        if self.peek() == "NOT":
            self.take()
            return ("not", self.unary())
        return self.primary()

    def primary(self) -> Any:
        tok = self.peek()
        if tok == "(":
            self.take()
            e = self.expr()
            self.take(")")
            return e
        if tok is not None and tok[0].isdigit():
            self.take()
            return ("num", float(tok) if ("." in tok or "E" in tok.upper()) else int(tok))
        if tok in ("TRUE", "FALSE"):
            self.take()
            return ("num", tok == "TRUE")
        if self.peek(1) == "(":
            name = self.take()
            self.take("(")
            args = [self.expr()]
            while self.peek() == ",":
                self.take()
                args.append(self.expr())
            self.take(")")
            return ("fn", name, args)
        return self.lvalue()


def _zero(typ: Any) -> Any:
    if isinstance(typ, tuple):
        _, lo, hi, base = typ
        return {"lo": lo, "data": [_zero(base) for _ in range(hi - lo + 1)]}
    if typ in _REAL_TYPES:
        return 0.0
    if typ in _INT_TYPES:
        return 0
    if typ == "BOOL":
        return False
    raise SyntaxError(f"unknown type {typ!r}")


class Machine:
    """Runs the POUs of one ST text. ``instance(name)`` makes a function block instance."""

    def __init__(self, text: str) -> None:
        self.pous = Parser(text).pous()

    def instance(self, name: str) -> dict[str, Any]:
        pou = self.pous[name]
        env: dict[str, Any] = {"__pou__": pou}
        for _sec, n, typ, init in pou.decls:
            if isinstance(typ, str) and typ in self.pous:
                env[n] = self.instance(typ)
                continue
            env[n] = _zero(typ)
            if init is not None:
                if init[0] == "list":
                    arr = env[n]["data"]
                    for j, e in enumerate(init[1]):
                        arr[j] = self.eval(e, env)
                else:
                    env[n] = self._cast(typ, self.eval(init, env))
        env["__types__"] = {n: typ for _s, n, typ, _i in pou.decls}
        return env

    def call(self, inst: dict[str, Any], **inputs: Any) -> dict[str, Any]:
        """Run one cycle of the FB instance with these inputs; returns the instance."""
        for k, v in inputs.items():
            inst[k.upper()] = v
        try:
            self.run(inst["__pou__"].body, inst)
        except _ExitLoopError as exc:
            raise SyntaxError("EXIT outside a loop") from exc
        return inst

    def _cast(self, typ: Any, v: Any) -> Any:
        if typ in _REAL_TYPES:
            return float(v)
        if typ in _INT_TYPES:
            if isinstance(v, float):
                raise TypeError(f"real {v!r} assigned to {typ}")
            return int(v)
        return v

    def run(self, stmts: list[Any], env: dict[str, Any]) -> None:
        for s in stmts:
            kind = s[0]
            if kind == "set":
                self.store(s[1], self.eval(s[2], env), env)
            elif kind == "if":
                for cond, body in s[1]:
                    if self.eval(cond, env):
                        self.run(body, env)
                        break
                else:
                    self.run(s[2], env)
            elif kind == "for":
                _, var, a, b, step, body = s
                i, hi, d = self.eval(a, env), self.eval(b, env), self.eval(step, env)
                try:
                    while (i <= hi) if d > 0 else (i >= hi):
                        env[var] = i
                        self.run(body, env)
                        i += d
                except _ExitLoopError:
                    pass
            elif kind == "case":
                sel = self.eval(s[1], env)
                for labels, body in s[2]:
                    if sel in labels:
                        self.run(body, env)
                        break
                else:
                    self.run(s[3], env)
            elif kind == "exit":
                raise _ExitLoopError
            elif kind == "call":
                inst = self.ref(s[1], env)
                for name, e in s[2]:
                    inst[name] = self.eval(e, env)
                self.run(inst["__pou__"].body, inst)
            else:
                raise SyntaxError(f"statement {kind}")

    def ref(self, node: Any, env: dict[str, Any]) -> Any:
        if node[0] == "var":
            return env[node[1]]
        if node[0] == "member":
            return self.ref(node[1], env)[node[2]]
        if node[0] == "index":
            arr = self.ref(node[1], env)
            return arr["data"][self._index(arr, node[2], env)]
        raise SyntaxError(f"not a reference: {node[0]}")

    def _index(self, arr: dict[str, Any], e: Any, env: dict[str, Any]) -> int:
        j = self.eval(e, env)
        if not isinstance(j, int) or isinstance(j, bool):
            raise TypeError(f"array index {j!r} is not an integer")
        k = j - arr["lo"]
        if not 0 <= k < len(arr["data"]):
            raise IndexError(f"array index {j} out of bounds")
        return k

    def store(self, node: Any, v: Any, env: dict[str, Any]) -> None:
        if node[0] == "var":
            name = node[1]
            if name not in env:
                raise NameError(f"undeclared {name}")
            env[name] = self._cast(env["__types__"].get(name), v)
        elif node[0] == "index":
            arr = self.ref(node[1], env)
            base = self._array_type(node[1], env)
            arr["data"][self._index(arr, node[2], env)] = self._cast(base, v)
        else:
            raise SyntaxError("assignment to a member of an instance")

    def _array_type(self, node: Any, env: dict[str, Any]) -> Any:
        if node[0] == "var":
            typ = env["__types__"][node[1]]
            return typ[3] if isinstance(typ, tuple) else None
        return None

    def eval(self, e: Any, env: dict[str, Any]) -> Any:
        kind = e[0]
        if kind == "num":
            return e[1]
        if kind in ("var", "member", "index"):
            return self.ref(e, env)
        if kind == "neg":
            return -self.eval(e[1], env)
        if kind == "not":
            return not self.eval(e[1], env)
        if kind == "bin":
            op = e[1]
            a = self.eval(e[2], env)
            if op == "AND":
                return bool(a) and bool(self.eval(e[3], env))
            if op == "OR":
                return bool(a) or bool(self.eval(e[3], env))
            b = self.eval(e[3], env)
            return _binary(op, a, b)
        if kind == "fn":
            return self.function(e[1], [self.eval(x, env) for x in e[2]])
        raise SyntaxError(f"expression {kind}")

    def function(self, name: str, args: list[Any]) -> Any:
        if name in self.pous and self.pous[name].kind == "FUNCTION":
            pou = self.pous[name]
            env = self.instance(name)
            ins = [n for sec, n, _t, _i in pou.decls if sec == "VAR_INPUT"]
            if len(ins) != len(args):
                raise TypeError(f"{name} takes {len(ins)} inputs, got {len(args)}")
            for n, v in zip(ins, args, strict=True):
                env[n] = self._cast(env["__types__"][n], v)
            env[name] = _zero(pou.ret)
            env["__types__"][name] = pou.ret
            self.run(pou.body, env)
            return env[name]
        builtin = {
            "MIN": lambda *a: min(a), "MAX": lambda *a: max(a), "ABS": abs, "EXP": math.exp,
            "EXPT": lambda a, b: a**b, "SQRT": math.sqrt, "TRUNC": lambda a: math.trunc(a),
        }  # fmt: skip
        if name in builtin:
            return builtin[name](*args)
        m = re.fullmatch(r"(\w+)_TO_(\w+)", name)
        if m and len(args) == 1:
            to = m.group(2)
            if to in _REAL_TYPES:
                return float(args[0])
            if to in _INT_TYPES:
                return math.trunc(args[0])
        raise NameError(f"unknown function {name}")


def _binary(op: str, a: Any, b: Any) -> Any:
    both_int = isinstance(a, int) and isinstance(b, int) and not isinstance(a, bool)
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        if both_int:
            q = abs(a) // abs(b)
            return q if (a >= 0) == (b >= 0) else -q
        return a / b
    if op == "MOD":
        if not both_int:
            raise TypeError("MOD of non-integers")
        return a - b * _binary("/", a, b)
    if op == "XOR":
        return bool(a) != bool(b)
    if op == "=":
        return a == b
    if op == "<>":
        return a != b
    if op == "<":
        return a < b
    if op == ">":
        return a > b
    if op == "<=":
        return a <= b
    if op == ">=":
        return a >= b
    raise SyntaxError(f"operator {op}")

"""PLCopen XML (TC6 XML, v2.01) container for the generated Structured Text function blocks.

Each FUNCTION_BLOCK becomes a <pou pouType="functionBlock"> whose <interface> lists the
declarations (inputVars, outputVars, localVars, constant localVars with their initial values)
and whose <body><ST> holds the statements verbatim. The declarations are read back from the ST
text this package generates (one declaration per ';', `(* *)` comments dropped).
"""

from __future__ import annotations

import re
from xml.sax.saxutils import escape, quoteattr

NS = "http://www.plcopen.org/xml/tc6_0201"
_SECTIONS = {
    "VAR_INPUT": ("inputVars", False),
    "VAR_OUTPUT": ("outputVars", False),
    "VAR CONSTANT": ("localVars", True),
    "VAR": ("localVars", False),
}
_ELEMENTARY = {"LREAL", "REAL", "DINT", "INT", "BOOL"}
_COMMENT = re.compile(r"\(\*.*?\*\)", re.S)
_ARRAY = re.compile(r"ARRAY\s*\[\s*(-?\d+)\s*\.\.\s*(-?\d+)\s*\]\s*OF\s*(\w+)", re.I)


def _split_fb(st: str) -> list[tuple[str, str | None, list[tuple[str, list[str]]], str]]:
    """(name, return type or None, [(section, [declarations])], body) per FUNCTION_BLOCK and
    FUNCTION of the ST text, in order."""
    blocks = []
    pattern = (r"^FUNCTION_BLOCK\s+(\w+)()(.*?)^END_FUNCTION_BLOCK"
               r"|^FUNCTION\s+(\w+)\s*:\s*(\w+)(.*?)^END_FUNCTION\b")  # fmt: skip
    for m in re.finditer(pattern, st, re.S | re.M):
        if m.group(1) is not None:
            name, ret, inner = m.group(1), None, m.group(3)
        else:
            name, ret, inner = m.group(4), m.group(5), m.group(6)
        sections = []
        pos = 0
        for sm in re.finditer(r"^(VAR_INPUT|VAR_OUTPUT|VAR CONSTANT|VAR)\s*$(.*?)^END_VAR\s*$",
                              inner, re.S | re.M):
            decls = [d.strip() for d in _COMMENT.sub("", sm.group(2)).split(";") if d.strip()]
            sections.append((sm.group(1), decls))
            pos = sm.end()
        blocks.append((name, ret, sections, inner[pos:].strip("\n") + "\n"))
    return blocks


def _type_xml(t: str) -> str:
    t = t.strip()
    am = _ARRAY.fullmatch(t)
    if am:
        lo, hi, base = am.groups()
        return (
            f'<array><dimension lower="{lo}" upper="{hi}"/>'
            f"<baseType>{_type_xml(base)}</baseType></array>"
        )
    if t.upper() in _ELEMENTARY:
        return f"<{t.upper()}/>"
    return f"<derived name={quoteattr(t)}/>"


def _value_xml(v: str) -> str:
    v = v.strip()
    if v.startswith("["):
        items = [x.strip() for x in v[1:-1].split(",") if x.strip()]
        inner = "".join(f"<value><simpleValue value={quoteattr(x)}/></value>" for x in items)
        return f"<arrayValue>{inner}</arrayValue>"
    return f"<simpleValue value={quoteattr(v)}/>"


def _variables(decls: list[str]) -> str:
    out = []
    for d in decls:
        names, _, rest = d.partition(":")
        vtype, _, init = rest.partition(":=")
        for n in (x.strip() for x in names.split(",")):
            xml = f"<variable name={quoteattr(n)}><type>{_type_xml(vtype)}</type>"
            if init.strip():
                xml += f"<initialValue>{_value_xml(init)}</initialValue>"
            out.append(xml + "</variable>")
    return "".join(out)


def plcopen_xml(st: str, project: str) -> str:
    """The PLCopen XML document holding every FUNCTION_BLOCK and FUNCTION of `st`."""
    pous = []
    for name, ret, sections, body in _split_fb(st):
        iface = [] if ret is None else [f"<returnType>{_type_xml(ret)}</returnType>"]
        for sec, decls in sections:
            tag, constant = _SECTIONS[sec]
            attr = ' constant="true"' if constant else ""
            iface.append(f"<{tag}{attr}>{_variables(decls)}</{tag}>")
        pous.append(
            f'<pou name={quoteattr(name)} pouType="{"function" if ret else "functionBlock"}">'
            f'<interface>{"".join(iface)}'
            f"</interface><body><ST><xhtml:p>{escape(body)}</xhtml:p></ST></body></pou>"
        )
    return (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f'<project xmlns="{NS}" xmlns:xhtml="http://www.w3.org/1999/xhtml">\n'
        '<fileHeader companyName="jumboctl" productName="jumboctl" productVersion="0.1.0" '
        'creationDateTime="2026-01-01T00:00:00"/>\n'
        f"<contentHeader name={quoteattr(project)}><coordinateInfo>"
        '<fbd><scaling x="1" y="1"/></fbd><ld><scaling x="1" y="1"/></ld>'
        '<sfc><scaling x="1" y="1"/></sfc></coordinateInfo></contentHeader>\n'
        "<types><dataTypes/><pous>\n" + "\n".join(pous) + "\n</pous></types>\n"
        "<instances><configurations/></instances>\n</project>\n"
    )

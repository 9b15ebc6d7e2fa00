"""The address space as a NodeSet2 XML export (what `jumboctl opcua --export-nodeset`
writes): its node ids and browse paths must stay what sites have configured
(tests/opcua/data/nodes.txt). The alarm conditions, made as alarms appear, are not in it.

A change to the address space that is meant: regenerate the list with
``JUMBOCTL_UPDATE_NODES=1 pytest tests/opcua/test_nodeset.py`` and say so in the change."""

from __future__ import annotations

import asyncio
import os
import re
from pathlib import Path

from lxml import etree

from jumboctl.opcua import RIG_NS

from .conftest import Rig

_CONDITION = re.compile(r";s=Jumbo\.Alarms\.[A-Z0-9_]+\.")

EXPECTED = Path(__file__).parent / "data" / "nodes.txt"
UA = "{http://opcfoundation.org/UA/2011/03/UANodeSet.xsd}"


def node_list(xml: Path) -> list[str]:
    """'<NodeClass> nsu=<uri>;<id> <browse path>' for every node of the file, sorted."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    root = etree.parse(str(xml), parser).getroot()
    uris = [u.text for u in root.find(f"{UA}NamespaceUris")]

    def full(nid: str) -> str:
        if nid.startswith("ns="):
            k, rest = nid[3:].split(";", 1)
            return f"nsu={uris[int(k) - 1]};{rest}"
        return nid

    nodes = {}
    for el in root:
        if not isinstance(el.tag, str) or not el.tag.startswith(f"{UA}UA"):
            continue
        bn = el.get("BrowseName")
        k, _, name = bn.rpartition(":")
        qual = f"{uris[int(k) - 1]}:{name}" if k not in ("", "0") else name
        nodes[el.get("NodeId")] = (el.tag[len(UA) + 2:], qual, el.get("ParentNodeId"))

    def path(nid: str) -> str:
        parts = []
        while nid in nodes:
            _, qual, parent = nodes[nid]
            parts.append(qual)
            nid = parent
        parts.append({"i=85": "Objects", "i=2253": "Server"}.get(nid, nid))
        return "/".join(reversed(parts))

    return sorted(f"{cls} {full(nid)} {path(nid)}" for nid, (cls, _, _) in nodes.items())


def test_node_ids_and_browse_paths_are_stable(rig: Rig, tmp_path: Path) -> None:
    xml = tmp_path / "rig.xml"
    done = asyncio.run_coroutine_threadsafe(
        rig.srv.server.export_xml_by_ns(str(xml), [RIG_NS]), rig.loop
    )
    done.result(30.0)
    got = [n for n in node_list(xml) if not _CONDITION.search(n)]
    assert len(got) > 300
    if os.environ.get("JUMBOCTL_UPDATE_NODES") == "1":
        EXPECTED.write_text("\n".join(got) + "\n", encoding="utf-8")
    want = EXPECTED.read_text(encoding="utf-8").splitlines()
    missing, extra = sorted(set(want) - set(got)), sorted(set(got) - set(want))
    assert not missing and not extra, {"missing": missing[:20], "new": extra[:20]}

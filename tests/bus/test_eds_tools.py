"""Our EDS files against CANopen tools we did not write (issue 20, D7): eds-utils'
``eds-validate`` (CiA 306 checker) and CanFestival's objdictgen (its own CiA 40x profile
tables), over every file of both layouts."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import canopen
import objdictgen
import pytest
from canopen.objectdictionary import ODArray, ODVariable
from eds_utils.core.file_io.read_eds import read_eds

from jumboctl.bus import bus_profile, export_eds
from jumboctl.rig import RigConfig, load_rig

#: Where our process objects differ from objdictgen's profile tables, on purpose (the
#: README's bus section and jumboctl.bus._profile's docstring give the reasons): the encoders'
#: position is signed (and carries the NaN marker), their speed 32-bit; in the axis layout the
#: combined devices carry other profiles' objects at those profiles' own indices.
DOCUMENTED = {
    ("DS-406", 0x6004, "type UNSIGNED32 -> INTEGER32"),
    ("DS-406", 0x6030, "type INTEGER16 -> INTEGER32"),
    ("DS-408", 0x6004, "not in the profile"),
    ("DS-408", 0x9130, "not in the profile"),
    ("DS-402", 0x6200, "not in the profile"),
    ("DS-402", 0x9130, "not in the profile"),
}
_TYPES = {3: "INTEGER16", 4: "INTEGER32", 5: "UNSIGNED8", 6: "UNSIGNED16", 7: "UNSIGNED32"}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> list[tuple[str, Path, int]]:
    cfg: RigConfig = load_rig()[0]
    out = []
    for layout in ("devices", "axis"):
        d = tmp_path_factory.mktemp(layout)
        for n in bus_profile(cfg, layout):
            p = d / f"{n.name}.eds"
            p.write_text(export_eds(n, 50))
            out.append((layout, p, n.node_id))
    return out


@pytest.fixture(scope="module")
def odg(files) -> dict[Path, objdictgen.Node]:
    """objdictgen's node of each file (LoadFile raises on a file it cannot take)."""
    return {p: objdictgen.LoadFile(str(p)) for _layout, p, _id in files}


def test_eds_validate_accepts_every_file(files) -> None:
    assert len(files) == 30 + 13
    for _layout, p, _id in files:
        _eds, errors = read_eds(str(p))  # what eds-validate runs
        assert errors == [], (p.name, errors[:3])
    exe = shutil.which("eds-validate") or str(Path(sys.executable).parent / "eds-validate")
    res = subprocess.run([exe, str(files[0][1])], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_objdictgen_loads_every_file_with_its_profile(files, odg) -> None:
    assert len(odg) == len(files)
    profiles = {node.ProfileName for node in odg.values()}
    assert profiles == {"DS-401", "DS-402", "DS-404", "DS-406", "DS-408"}


def test_mapped_objects_are_mappable_and_baud_rates_are_set(files) -> None:
    for _layout, p, nid in files:
        d = canopen.import_od(str(p), nid)
        assert 1_000_000 in d.device_information.allowed_baudrates
        assert 500_000 in d.device_information.allowed_baudrates
        for mapi in [i for i in d.indices if 0x1600 <= i < 0x1800 or 0x1A00 <= i < 0x1C00]:
            for k in range(1, d[mapi][0].default + 1):
                v = d[mapi][k].default
                idx, sub = v >> 16, (v >> 8) & 0xFF
                obj = d[idx] if isinstance(d[idx], ODVariable) else d[idx][sub]
                assert obj.pdo_mappable, (p.name, hex(idx), sub)
                assert len(obj) == v & 0xFF
        assert not d[0x1018][1].pdo_mappable


def test_profile_objects_are_typed_as_the_profiles_type_them(files, odg) -> None:
    """Every process object against objdictgen's table of the node's device profile: the same
    structure (VAR, ARRAY, RECORD) and data type, except the documented differences."""
    found = set()
    for _layout, p, nid in files:
        node = odg[p]
        d = canopen.import_od(str(p), nid)
        for idx in [i for i in d.indices if 0x6000 <= i <= 0x9FFF]:
            prof = node.Profile.get(idx)
            if prof is None:
                found.add((node.ProfileName, idx, "not in the profile"))
                continue
            obj = d[idx]
            kind = 1 if isinstance(obj, ODVariable) else 7 if isinstance(obj, ODArray) else 3
            assert kind == prof["struct"], (p.name, hex(idx), kind, prof["struct"])
            var = obj if kind == 1 else obj[1]
            want = prof["values"][0 if kind == 1 else 1]["type"]
            if want != var.data_type:
                found.add((node.ProfileName, idx,
                           f"type {_TYPES[want]} -> {_TYPES[var.data_type]}"))  # fmt: skip
    assert found == DOCUMENTED

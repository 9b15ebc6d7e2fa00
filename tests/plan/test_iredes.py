"""IREDES DRPPlan reader/writer: round trips, unknown elements, hostile and malformed files."""

from __future__ import annotations

import math
import socket
import zlib
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from jumboctl.errors import ConfigFormatError, PlanFormatError
from jumboctl.plan import DrillPlan, Hole, TunnelProfile, example_plan, iredes_bytes, read_iredes
from jumboctl.plan._iredes import _parse, _parser, file_to_plan, iredes_from_bytes, plan_to_file

HEAD = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<DRPPlan xmlns="http://www.iredes.org/xml/DrillRig" xmlns:IR="http://www.iredes.org/xml"'
    ' IRVersion="V 1.0" IRDownwCompat="V 1.0">\n'
)


def hole_xml(hid: str = "1", x: str = "0.2", z_end: str = "4.0", extra: str = "") -> str:
    return (
        f"<Hole><HoleId>{hid}</HoleId><HoleName>CUT{hid}</HoleName>"
        f"<StartPoint><IR:PointX>{x}</IR:PointX><IR:PointY>2.5</IR:PointY>"
        f"<IR:PointZ>0.0</IR:PointZ></StartPoint>"
        f"<EndPoint><IR:PointX>{x}</IR:PointX><IR:PointY>2.5</IR:PointY>"
        f"<IR:PointZ>{z_end}</IR:PointZ></EndPoint>"
        f"<TypeOfHole>Undefined</TypeOfHole><DrillBitDia>45</DrillBitDia>{extra}</Hole>"
    )


def doc(holes: str, top: str = "") -> bytes:
    return (HEAD + "<IR:PlanId>T1</IR:PlanId>" + top + "<DrillPlan>" + holes + "</DrillPlan>"
            + "</DRPPlan>\n").encode()  # fmt: skip


def write(tmp_path: Path, data: bytes | str, name: str = "p.xml") -> Path:
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


def same_plan(a: DrillPlan, b: DrillPlan) -> None:
    assert [h.hole_id for h in a.holes] == [h.hole_id for h in b.holes]
    for ha, hb in zip(a.holes, b.holes, strict=True):
        assert ha.hole_type == hb.hole_type
        np.testing.assert_array_equal(ha.collar, hb.collar)
        np.testing.assert_array_equal(ha.toe, hb.toe)
        assert ha.diameter == pytest.approx(hb.diameter, abs=1e-15)
        assert ha.order == hb.order
        assert (ha.lookout is None) == (hb.lookout is None)
        if ha.lookout is not None:
            assert ha.lookout == pytest.approx(hb.lookout, abs=1e-15)
    assert a.round_length == b.round_length
    assert a.profile == b.profile
    np.testing.assert_allclose(a.reference_point, b.reference_point, atol=1e-15)
    np.testing.assert_allclose(a.reference_direction, b.reference_direction, atol=1e-15)


def test_round_trip_example(tmp_path: Path) -> None:
    plan = example_plan()
    p = write(tmp_path, iredes_bytes(plan))
    back = read_iredes(p)
    same_plan(plan, back)
    assert back.warnings == ()
    # and again: the second export is byte-identical apart from the dates
    again = iredes_bytes(back, created=None)
    assert read_iredes(write(tmp_path, again, "q.xml")).n_holes == plan.n_holes


def test_round_trip_orders_and_reference(tmp_path: Path) -> None:
    holes = [
        Hole("A", "contour", [0, 1.0, 2.0], [4.0, 1.2, 2.0], 0.048, order=3, lookout=0.05),
        Hole("B", "relief", [0, 0.0, 2.0], [4.0, 0.0, 2.0], 0.102, order=0),
    ]
    plan = DrillPlan(
        tuple(holes),
        plan_id="X",
        round_length=4.0,
        profile=TunnelProfile("arch-wall", 7.0, 6.0, 5.0),
        reference_point=[0.0, 0.5, 1.6],
        reference_direction=[1.0, 0.02, 0.0],
    )
    back = read_iredes(write(tmp_path, iredes_bytes(plan)))
    same_plan(plan, back)


def test_axes_convention() -> None:
    p = np.array([1.5, -0.25, 3.0])  # plan: 1.5 m deep, 0.25 m right, 3 m up
    f = plan_to_file(p)
    np.testing.assert_array_equal(f, [0.25, 3.0, 1.5])  # file: right, up, into the rock
    np.testing.assert_array_equal(file_to_plan(f), p)


def test_minimal_documented_example(tmp_path: Path) -> None:
    """The two-hole plan of jumbo_domain.md §2.3 (types from the hole names)."""
    con = (
        hole_xml("2", x="4.30")
        .replace("CUT2", "CON17")
        .replace(
            "<IR:PointX>4.30</IR:PointX><IR:PointY>2.5</IR:PointY><IR:PointZ>4.0",
            "<IR:PointX>4.51</IR:PointX><IR:PointY>2.5</IR:PointY><IR:PointZ>3.99",
        )
    )
    plan = read_iredes(write(tmp_path, doc("<NumberOfHoles>2</NumberOfHoles>" + hole_xml() + con)))
    assert plan.types() == ["cut", "contour"]
    h = plan.holes[1]
    np.testing.assert_allclose(h.collar, [0.0, -4.30, 2.5])
    assert math.degrees(h.angle_to_axis) == pytest.approx(math.degrees(math.atan2(0.21, 3.99)))
    assert plan.round_length == pytest.approx(3.995)


def test_unknown_elements_kept_and_reported(tmp_path: Path) -> None:
    extra = '<Vendor xmlns="urn:acme">7</Vendor>'
    top = '<acme:Site xmlns:acme="urn:acme">North</acme:Site>'
    plan = read_iredes(write(tmp_path, doc(hole_xml(extra=extra) + hole_xml("2", x="0.6"), top)))
    assert any("Vendor" in w for w in plan.warnings)
    assert any("Site" in w for w in plan.warnings)
    assert "urn:acme" in plan.holes[0].extensions[0]
    back = read_iredes(write(tmp_path, iredes_bytes(plan), "b.xml"))
    assert "Vendor" in back.holes[0].extensions[0]
    assert any("North" in x for x in back.extensions)


def test_checksum_written_and_checked(tmp_path: Path) -> None:
    data = iredes_bytes(example_plan())
    start = data.index(b"<IR:ChkSum>") + len(b"<IR:ChkSum>")
    end = data.index(b"</IR:ChkSum>")
    want = int(data[start:end])
    assert zlib.crc32(data[:start] + b"0" + data[end:]) & 0xFFFFFFFF == want
    assert read_iredes(write(tmp_path, data)).warnings == ()
    bad = data.replace(b"<IR:PlanName>", b"<IR:PlanName>x", 1)
    plan = read_iredes(write(tmp_path, bad, "bad.xml"))
    assert any("ChkSum" in w for w in plan.warnings)


# --------------------------------------------------------------- hostile and malformed files


def expect_error(tmp_path: Path, data: bytes | str, *words: str) -> PlanFormatError:
    p = write(tmp_path, data)
    with pytest.raises(PlanFormatError) as ei:
        read_iredes(p)
    msg = str(ei.value)
    assert str(p) in msg
    for w in words:
        assert w in msg, msg
    assert isinstance(ei.value, ConfigFormatError)
    return ei.value


def test_external_entity_never_read(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-42")
    data = (
        '<?xml version="1.0"?>\n'
        f'<!DOCTYPE DRPPlan [<!ENTITY xxe SYSTEM "file://{secret}">]>\n'
        + HEAD.split("\n", 1)[1]
        + "<IR:PlanId>&xxe;</IR:PlanId><DrillPlan>"
        + hole_xml()
        + "</DrillPlan></DRPPlan>"
    )
    err = expect_error(tmp_path, data, "DOCTYPE")
    assert "TOP-SECRET" not in str(err)
    with pytest.raises(PlanFormatError, match="DOCTYPE"):
        _parse(data.encode(), tmp_path / "x.xml")
    # the parser settings on their own (without the DOCTYPE refusal) do not expand it either
    root = etree.fromstring(data.encode(), parser=_parser())
    assert b"TOP-SECRET" not in etree.tostring(root)


@pytest.fixture
def listener() -> socket.socket:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    s.setblocking(False)
    yield s
    s.close()


def _no_connection(s: socket.socket) -> bool:
    try:
        conn, _ = s.accept()
    except BlockingIOError:
        return True
    conn.close()
    return False


def test_parameter_entity_no_network(tmp_path: Path, listener: socket.socket) -> None:
    port = listener.getsockname()[1]
    data = (
        '<?xml version="1.0"?>\n'
        f'<!DOCTYPE DRPPlan [<!ENTITY % ext SYSTEM "http://127.0.0.1:{port}/evil.dtd"> %ext;]>\n'
        + HEAD.split("\n", 1)[1]
        + "<DrillPlan>"
        + hole_xml()
        + "</DrillPlan></DRPPlan>"
    )
    expect_error(tmp_path, data, "DOCTYPE")
    with pytest.raises(PlanFormatError):
        _parse(data.encode(), tmp_path / "x.xml")
    with pytest.raises(etree.XMLSyntaxError):  # the parser alone: no fetch, an error
        etree.fromstring(data.encode(), parser=_parser())
    assert _no_connection(listener)


def test_external_dtd_no_network(tmp_path: Path, listener: socket.socket) -> None:
    port = listener.getsockname()[1]
    data = (
        '<?xml version="1.0"?>\n'
        f'<!DOCTYPE DRPPlan SYSTEM "http://127.0.0.1:{port}/plan.dtd">\n'
        + HEAD.split("\n", 1)[1]
        + "<DrillPlan>"
        + hole_xml()
        + "</DrillPlan></DRPPlan>"
    )
    expect_error(tmp_path, data, "DOCTYPE")
    with pytest.raises(PlanFormatError):
        _parse(data.encode(), tmp_path / "x.xml")
    with pytest.raises(etree.XMLSyntaxError):  # the parser alone: no fetch, an error
        etree.fromstring(data.encode(), parser=_parser())
    assert _no_connection(listener)


def test_billion_laughs(tmp_path: Path) -> None:
    ents = ['<!ENTITY lol "lol">'] + [
        f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">'
        for i in range(1, 10)
    ]
    data = (
        '<?xml version="1.0"?>\n<!DOCTYPE DRPPlan ['
        + "".join(ents)
        + "]>\n"
        + HEAD.split("\n", 1)[1]
        + "<IR:PlanId>&lol9;</IR:PlanId><DrillPlan>"
        + hole_xml()
        + "</DrillPlan></DRPPlan>"
    )
    expect_error(tmp_path, data, "DOCTYPE")
    with pytest.raises(PlanFormatError):
        _parse(data.encode(), tmp_path / "x.xml")
    try:  # the parser alone: either an error or the entity left unexpanded
        root = etree.fromstring(data.encode(), parser=_parser())
        assert len(etree.tostring(root)) < 100_000
    except etree.XMLSyntaxError:
        pass


def test_huge_file_capped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("JUMBOCTL_MAX_INPUT_BYTES", "100000")
    body = hole_xml() * 2000
    expect_error(tmp_path, doc(body), "limit of 100000 bytes")


def test_deep_nesting_refused(tmp_path: Path) -> None:
    deep = "<a>" * 5000 + "</a>" * 5000
    expect_error(tmp_path, doc(hole_xml(extra=deep)), "not well-formed")


def test_wrong_namespace(tmp_path: Path) -> None:
    data = doc(hole_xml()).replace(b"http://www.iredes.org/xml/DrillRig", b"urn:other", 1)
    expect_error(tmp_path, data, "expected DRPPlan in http://www.iredes.org/xml/DrillRig", ":2")


def test_missing_coordinate(tmp_path: Path) -> None:
    data = doc(hole_xml().replace("<IR:PointZ>0.0</IR:PointZ>", "", 1))
    expect_error(tmp_path, data, "<StartPoint>", "missing IR:PointZ")


def test_nan_coordinate(tmp_path: Path) -> None:
    expect_error(tmp_path, doc(hole_xml(x="NaN")), "<IR:PointX>", "not a finite number")


def test_text_coordinate(tmp_path: Path) -> None:
    expect_error(tmp_path, doc(hole_xml(x="two")), "<IR:PointX>", "'two' is not a number")


def test_degenerate_hole(tmp_path: Path) -> None:
    expect_error(tmp_path, doc(hole_xml(z_end="0.0")), "<Hole>", "length")


def test_no_holes(tmp_path: Path) -> None:
    expect_error(tmp_path, doc(""), "no Hole elements")


def test_not_xml(tmp_path: Path) -> None:
    expect_error(tmp_path, b"\x00\x01garbage", "not well-formed")
    expect_error(tmp_path, doc(hole_xml())[:-20], "not well-formed")


def test_line_numbers(tmp_path: Path) -> None:
    text = doc(hole_xml() + "\n\n" + hole_xml("2", x="inf")).decode()
    err = expect_error(tmp_path, text, "<IR:PointX>")
    assert err.line == text[: text.index(">inf<")].count("\n") + 1


def test_bytes_api_names_source() -> None:
    with pytest.raises(PlanFormatError, match=r"upload\.xml"):
        iredes_from_bytes(b"<x/>", "upload.xml")


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_coord = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(
    holes=st.lists(
        st.tuples(
            st.floats(-1.0, 20.0),  # collar x: not behind the face (FACE_TOLERANCE)
            _coord,
            _coord,
            st.floats(0.2, 6.0),
            _coord,
            _coord,
            st.sampled_from(["cut", "stoping", "contour", "lifter", "relief"]),
            st.floats(0.02, 0.3),
        ),
        min_size=1,
        max_size=8,
    )
)
def test_round_trip_property(holes: list[tuple]) -> None:
    hs = []
    for k, (x, y, z, depth, dy, dz, kind, dia) in enumerate(holes):
        toe = [x + depth, y + 0.1 * dy / 20 * depth, z + 0.1 * dz / 20 * depth]
        hs.append(Hole(f"H{k}", kind, [x, y, z], toe, dia, order=k))
    plan = DrillPlan(tuple(hs), plan_id="P", round_length=3.0)
    back = iredes_from_bytes(iredes_bytes(plan), "mem.xml")
    same_plan(plan, back)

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


# ------------------------------------------------- DRPPlan as other tools write it (round 2)


def _col(vals: tuple[float, float, float, float], pre: str = "IR") -> str:
    x, y, z, w = vals
    return (f"<{pre}:Col><{pre}:x>{x:.3f}</{pre}:x><{pre}:y>{y:.3f}</{pre}:y>"
            f"<{pre}:z>{z:.3f}</{pre}:z><{pre}:w>{w:.3f}</{pre}:w></{pre}:Col>")  # fmt: skip


def _kirra_style(holes: list[tuple[str, tuple[float, ...], tuple[float, ...], str]],
                 pre: str = "IR", checksum: str = "decimal",
                 tmatrix: tuple[tuple[float, float, float, float], ...] | None = None) -> bytes:
    """A plan laid out the way public writers lay it out (Kirra's IREDESWriter and the
    quality-log writers found with it): CRLF line ends, a comment before the root, extra
    version attributes, a DrillPosPlan with its own GenHead and PlanId, TMatrix columns as
    x/y/z/w children, PlanIdRef and Bearing, integer TypeOfHole, HoleOptions in a vendor
    namespace, EquipmentData in no namespace, and the CRC-32 over the text with 0 in it."""
    tm = tmatrix or ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))
    ns = f'xmlns:{pre}="http://www.iredes.org/xml"'
    head = [
        '<?xml version="1.0" encoding="UTF-8"?>', "<!-- Generated by a test in Kirra's layout -->",
        f'<DRPPlan {ns} IRVersion="V 1.0" IRDownwCompat="V 1.0" DRPPlanDownwCompat="V 1.0" '
        'DRPPlanVersion="V 1.0" xmlns="http://www.iredes.org/xml/DrillRig">',
        f"  <{pre}:GenHead><{pre}:FileCreateDate>2026-12-16T08:00:00</{pre}:FileCreateDate>",
        f'    <{pre}:IRversion DownwCompat="V 1.0">V 1.0</{pre}:IRversion></{pre}:GenHead>',
        f"  <{pre}:PlanId>K-17</{pre}:PlanId><{pre}:PlanName>K-17</{pre}:PlanName>",
        f"  <{pre}:Comment>Notes</{pre}:Comment><{pre}:Project>S(Site)</{pre}:Project>",
        f"  <{pre}:WorkOrder>S(WorkOrder)</{pre}:WorkOrder>",
        '  <DrillPosPlan IRVersion="V 1.0" IRDownwCompat="V 1.0">',
        f"    <{pre}:GenHead><{pre}:FileCreateDate>2026-12-16T08:00:00</{pre}:FileCreateDate>"
        f"</{pre}:GenHead><{pre}:PlanId>K-17</{pre}:PlanId>",
        "    <PositionData><Coordsystem>",
        f"      <{pre}:CoordSysName>local</{pre}:CoordSysName><{pre}:TMatrix>",
        *(f"        {_col(c, pre)}" for c in tm),
        f"      </{pre}:TMatrix><{pre}:CsysType>L</{pre}:CsysType></Coordsystem>",
        "      <PlanIdRef /><Bearing>0.000</Bearing></PositionData>",
        "  </DrillPosPlan>", "  <DrillPlan>", f"  <NumberOfHoles>{len(holes)}</NumberOfHoles>",
    ]  # fmt: skip
    for hid, c, t, toh in holes:
        head += [
            f"    <Hole><HoleId>{hid}</HoleId><HoleName>{hid}</HoleName>",
            f"      <StartPoint><{pre}:PointX>{c[0]:.3f}</{pre}:PointX><{pre}:PointY>{c[1]:.3f}"
            f"</{pre}:PointY><{pre}:PointZ>{c[2]:.3f}</{pre}:PointZ></StartPoint>",
            f"      <EndPoint><{pre}:PointX>{t[0]:.3f}</{pre}:PointX><{pre}:PointY>{t[1]:.3f}"
            f"</{pre}:PointY><{pre}:PointZ>{t[2]:.3f}</{pre}:PointZ></EndPoint>",
            f"      <TypeOfHole>{toh}</TypeOfHole><DrillBitDia>45</DrillBitDia><MwdOn>1</MwdOn>",
            '      <HoleOptions xmlns:opt="opt"><opt:HoleData><ExtendedHoleStatus>Undrilled'
            "</ExtendedHoleStatus></opt:HoleData></HoleOptions>",
            "    </Hole>",
        ]
    head += [
        '    <EquipmentData xmlns=""><IR:OptionData xmlns:IR="http://www.iredes.org/xml" />'
        "</EquipmentData>",
        "  </DrillPlan>",
        f"  <{pre}:GenTrailer><{pre}:FileCloseDate>2026-12-16T08:00:00</{pre}:FileCloseDate>",
        f"    <{pre}:ChkSum>0</{pre}:ChkSum></{pre}:GenTrailer>", "</DRPPlan>",
    ]  # fmt: skip
    text = "\r\n".join(head).encode()
    crc = zlib.crc32(text) & 0xFFFFFFFF
    value = {"decimal": str(crc), "hex": f"{crc:X}", "0x": f"0x{crc:08x}", "blank": " "}[checksum]
    marker = f"<{pre}:ChkSum>0</{pre}:ChkSum>".encode()
    return text.replace(marker, marker.replace(b">0<", f">{value}<".encode()))


_KHOLES = [
    ("1", (0.2, 2.5, 0.0), (0.25, 2.5, 4.4), "1"),
    ("2", (-1.1, 1.0, 0.0), (-1.2, 0.9, 4.4), "Undefined"),
    ("CON3", (2.8, 0.5, 0.0), (3.0, 0.45, 4.39), "Contour"),
]


@pytest.mark.parametrize("checksum", ["decimal", "hex", "0x", "blank"])
@pytest.mark.parametrize("pre", ["IR", "ir", "g"])
def test_plans_in_the_layout_of_public_writers_are_read(
    tmp_path: Path, pre: str, checksum: str
) -> None:
    data = _kirra_style(_KHOLES, pre=pre, checksum=checksum)
    assert b"\r\n" in data and b"<IR:x>" in data if pre == "IR" else True
    plan = read_iredes(write(tmp_path, data))
    assert [h.hole_id for h in plan.holes] == ["1", "2", "CON3"]
    assert plan.types() == ["stoping", "stoping", "contour"]
    np.testing.assert_allclose(plan.holes[0].collar, file_to_plan(np.array([0.2, 2.5, 0.0])))
    np.testing.assert_allclose(plan.holes[2].toe, file_to_plan(np.array([3.0, 0.45, 4.39])))
    assert plan.holes[1].diameter == pytest.approx(0.045)
    np.testing.assert_allclose(plan.reference_direction, [1.0, 0.0, 0.0])  # identity TMatrix
    np.testing.assert_allclose(plan.reference_point, [0.0, 0.0, 0.0])
    assert plan.plan_id == "K-17" and plan.project == "S(Site)"
    assert not any("ChkSum" in w for w in plan.warnings), plan.warnings  # the CRC matched
    assert not any("EquipmentData" in w for w in plan.warnings)
    # round trip: our file of it reads back to the same plan
    back = read_iredes(write(tmp_path, iredes_bytes(plan), "back.xml"))
    same_plan(plan, back)


def test_a_changed_byte_breaks_the_checksum_in_every_notation(tmp_path: Path) -> None:
    for checksum in ("decimal", "hex", "0x"):
        data = _kirra_style(_KHOLES, checksum=checksum).replace(b"Notes", b"Nates")
        plan = read_iredes(write(tmp_path, data))
        assert any("does not match the CRC-32" in w for w in plan.warnings), checksum


def test_tmatrix_columns_in_either_form_give_the_reference_line(tmp_path: Path) -> None:
    """A heading of 10 deg to the right and the line 0.3 m left, 1.2 m up: as x/y/z/w children
    and as text columns, both read as the same reference line; ours writes it back the same."""
    a = math.radians(10.0)
    right = (math.cos(a), 0.0, -math.sin(a), 0.0)
    up = (0.0, 1.0, 0.0, 0.0)
    into = (math.sin(a), 0.0, math.cos(a), 0.0)
    point = (-0.3, 1.2, 0.0, 1.0)
    kids = read_iredes(write(tmp_path, _kirra_style(_KHOLES, tmatrix=(right, up, into, point))))
    want_d = file_to_plan(np.array(into[:3]))
    np.testing.assert_allclose(kids.reference_direction, want_d, atol=2e-3)  # 3 decimals
    np.testing.assert_allclose(kids.reference_point, [0.0, 0.3, 1.2], atol=1e-9)
    text = iredes_bytes(kids)
    assert b"<IR:Col>" in text and b"<IR:x>" not in text  # ours: four numbers per column
    back = read_iredes(write(tmp_path, text, "t.xml"))
    np.testing.assert_allclose(back.reference_direction, kids.reference_direction, atol=1e-15)
    # a column that is neither form, and a matrix that is not a rigid transform
    bad = _kirra_style(_KHOLES).replace(b"<IR:w>0.000</IR:w>", b"<IR:v>0.000</IR:v>", 1)
    with pytest.raises(PlanFormatError, match=r"IR:w|unexpected element"):
        read_iredes(write(tmp_path, bad, "bad.xml"))
    scaled = _kirra_style(_KHOLES, tmatrix=((5, 0, 0, 0), up, into, point))
    with pytest.raises(PlanFormatError, match="rigid transform"):
        read_iredes(write(tmp_path, scaled, "scaled.xml"))


def test_a_backwards_reference_line_and_holes_behind_the_face_are_refused(tmp_path: Path) -> None:
    back = ((-1, 0, 0, 0), (0, 1, 0, 0), (0, 0, -1, 0), (0, 0, 0, 1))  # into the rock reversed
    with pytest.raises(PlanFormatError, match="reference_direction"):
        read_iredes(write(tmp_path, _kirra_style(_KHOLES, tmatrix=back)))
    behind = [("1", (0.2, 2.5, -3.0), (0.25, 2.5, 1.4), "1")]
    with pytest.raises(PlanFormatError, match="behind the face"):
        read_iredes(write(tmp_path, _kirra_style(behind), "behind.xml"))
    far = _kirra_style([("1", (0.2, 2.5, 0.0), (0.25, 2.5, 4.4), "1")])
    far = far.replace(b"4.400</IR:PointZ>", b"1e300</IR:PointZ>")  # overflows when squared
    with pytest.raises(PlanFormatError, match=r"within .100000 m"):
        read_iredes(write(tmp_path, far, "far.xml"))

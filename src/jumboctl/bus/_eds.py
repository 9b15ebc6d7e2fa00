"""An EDS writer (CiA 306-1 v1.3, electronic data sheet of a CANopen device).

Written here rather than with canopen's exporter, which leaves out keys that CANopen tools
require ([FileInfo] FileName/FileVersion/..., [DeviceInfo] OrderCode, Granularity, ...) and
writes ``PDOMapping=0x0`` where CiA 306 has ``0``/``1``. Sections, in this order:

[FileInfo], [DeviceInfo] (with BaudRate_<kbit/s>), [DummyUsage], [Comments],
[MandatoryObjects] (0x1000, 0x1001, 0x1018), [OptionalObjects] (the other 0x1000..0x1FFF and
0x6000..0xFFFF objects), [ManufacturerObjects] (0x2000..0x5FFF), then one section per object:
``[1018]`` (ParameterName, ObjectType 0x7 VAR / 0x8 ARRAY / 0x9 RECORD, SubNumber) and
``[1018sub1]`` per sub-index (ParameterName, ObjectType, DataType, AccessType, DefaultValue,
PDOMapping). Values are written as the node's own numbers, not as ``$NODEID+...`` formulas:
each file describes one node.
"""

from __future__ import annotations

import datetime as _dt

from canopen import objectdictionary as od

from jumboctl.bus._profile import BAUD_RATES

_ALL_RATES = (10, 20, 50, 125, 250, 500, 800, 1000)


def _hex(v: int) -> str:
    return f"0x{v:X}" if v >= 0 else str(v)


def _var_lines(v: od.ODVariable) -> list[str]:
    default = v.default if v.default is not None else 0
    return [
        f"ParameterName={v.name}",
        "ObjectType=0x7",
        f"DataType=0x{v.data_type:04X}",
        f"AccessType={v.access_type}",
        f"DefaultValue={_hex(int(default))}",
        f"PDOMapping={1 if v.pdo_mappable else 0}",
    ]


def write_eds(d: od.ObjectDictionary, file_name: str, now: _dt.datetime | None = None) -> str:
    """The EDS text of object dictionary ``d`` (module docstring); ``now`` dates the file
    (default: the current UTC time)."""
    now = now or _dt.datetime.now(_dt.UTC)
    date, time = now.strftime("%m-%d-%Y"), now.strftime("%I:%M%p")
    info = d.device_information
    rates = info.allowed_baudrates or {1000 * r for r in BAUD_RATES}
    sec: list[list[str]] = []
    sec.append([
        "[FileInfo]", f"FileName={file_name}", "FileVersion=1", "FileRevision=0",
        "EDSVersion=4.0", f"Description={info.product_name}", f"CreationTime={time}",
        f"CreationDate={date}", "CreatedBy=jumboctl", f"ModificationTime={time}",
        f"ModificationDate={date}", "ModifiedBy=jumboctl",
    ])  # fmt: skip
    sec.append([
        "[DeviceInfo]", f"VendorName={info.vendor_name}",
        f"VendorNumber={_hex(info.vendor_number)}",
        f"ProductName={info.product_name}", f"ProductNumber={_hex(info.product_number)}",
        f"RevisionNumber={_hex(info.revision_number or 0)}", f"OrderCode={info.order_code}",
        *(f"BaudRate_{r}={int(1000 * r in rates)}" for r in _ALL_RATES),
        "SimpleBootUpMaster=0", "SimpleBootUpSlave=1", "Granularity=8",
        "DynamicChannelsSupported=0", "GroupMessaging=0",
        f"NrOfRXPDO={info.nr_of_RXPDO}", f"NrOfTXPDO={info.nr_of_TXPDO}", "LSS_Supported=0",
    ])  # fmt: skip
    sec.append(["[DummyUsage]", *(f"Dummy000{k}=0" for k in range(1, 8))])
    sec.append(["[Comments]", "Lines=0"])
    idx = sorted(d.indices)
    mandatory = [i for i in idx if i in (0x1000, 0x1001, 0x1018)]
    optional = [i for i in idx if (0x1000 <= i <= 0x1FFF and i not in mandatory) or i >= 0x6000]
    manufacturer = [i for i in idx if 0x2000 <= i <= 0x5FFF]
    for head, lst in (("MandatoryObjects", mandatory), ("OptionalObjects", optional),
                      ("ManufacturerObjects", manufacturer)):  # fmt: skip
        sec.append([f"[{head}]", f"SupportedObjects={len(lst)}",
                    *(f"{k}=0x{i:04X}" for k, i in enumerate(lst, 1))])  # fmt: skip
    for i in idx:
        obj = d[i]
        if isinstance(obj, od.ODVariable):
            sec.append([f"[{i:04X}]", *_var_lines(obj)])
            continue
        kind = "0x8" if isinstance(obj, od.ODArray) else "0x9"
        subs = sorted(obj.subindices)
        sec.append([f"[{i:04X}]", f"ParameterName={obj.name}", f"ObjectType={kind}",
                    f"SubNumber=0x{len(subs):X}"])  # fmt: skip
        for s in subs:
            sec.append([f"[{i:04X}sub{s:X}]", *_var_lines(obj.subindices[s])])
    for lines in sec:
        for ln in lines[1:]:
            if "=" in ln.split("=", 1)[1] or "\n" in ln:
                raise ValueError(f"EDS {file_name}: value with '=' or a newline: {ln!r}")
    return "\n\n".join("\n".join(lines) for lines in sec) + "\n"

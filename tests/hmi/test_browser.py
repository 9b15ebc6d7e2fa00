"""The operator page in a real browser (issue 10, item 4): Playwright's sync API driving Debian's
chromium package (/usr/bin/chromium, installed by apt; never a browser download).

Every wait is on a state (a DOM attribute, the rig program's state) with a generous limit; no test
measures a duration. With JUMBOCTL_SCREENSHOT=<path> the hole test also saves the page at 1280x800
mid-round (docs/img/hmi.png is made that way).

Setup only (`start_rig`, `command_when_active`) repeats a start that a scan overrun undid: on the
shared 2-core machine the runtime's watchdog (60 ms of wall lateness) can trip while chromium
starts, which puts the rig in safe stop. The behaviour under test is never retried.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
from playwright.sync_api import Browser, Page, sync_playwright

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
VIEWPORT = {"width": 1280, "height": 800}
WAIT_MS = 30_000  # generous: a loaded 2-core machine
#: a jog's travel after its connection drops, in seconds at full lever (jog speed x this):
#: the 0.5 s wall dead-man + one tick + 0.35 s of slack (measured: 0.56 s hung page, 0.13 s closed)
DROP_TRAVEL_S = 0.9


# ---------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    """Debian's chromium, headless, one per test module (per xdist worker)."""
    assert os.path.exists(CHROMIUM), f"{CHROMIUM} missing: apt-get install -y chromium"
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


class PageErrors(list[str]):
    """JavaScript exceptions raised in a page (a test ends with none)."""


def open_page(browser: Browser, url: str, token: str | None = None) -> tuple[Page, PageErrors]:
    """A 1280x800 touch page on the server, logged in by the URL fragment, socket online."""
    ctx = browser.new_context(viewport=VIEWPORT, has_touch=True, device_scale_factor=1)
    page = ctx.new_page()
    errors = PageErrors()
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url + "/" + (f"#token={token}" if token else ""))
    page.wait_for_selector('#conn[data-state="online"]', timeout=WAIT_MS)
    page.wait_for_selector("#joints .joint", timeout=WAIT_MS)
    return page, errors


def wait_for(pred: Callable[[], Any], what: str, timeout: float = 30.0, every: float = 0.05) -> Any:
    """Poll pred until it is truthy (returns its value); fail naming `what` after timeout s."""
    end = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(every)


def post(url: str, name: str, args: dict[str, Any] | None = None, token: str | None = None) -> Any:
    """POST a command over HTTP; returns (status code, JSON answer)."""
    h = {"Authorization": f"Bearer {token}"} if token else {}
    r = httpx.post(f"{url}/api/v1/commands/{name}", json=args or {}, headers=h, timeout=10.0)
    return r.status_code, r.json()


def get(url: str, path: str, token: str | None = None) -> Any:
    h = {"Authorization": f"Bearer {token}"} if token else {}
    r = httpx.get(f"{url}/api/v1/{path}", headers=h, timeout=10.0)
    r.raise_for_status()
    return r.json()


def snapshot(url: str, token: str | None = None) -> dict[str, Any]:
    """GET /api/v1/status: the snapshot's data."""
    st = get(url, "status", token)
    return st["data"] if "data" in st and "seq" in st else st


def program_status(server: Any) -> dict[str, Any]:
    """The rig program's own status, read on the rig thread."""
    return server.service.call(lambda s: s.program.status())


def start_rig(server: Any, token: str | None = None, operation: str = "auto") -> None:
    """E-stop released, reset, enabled, pump started: wait until the program is ACTIVE.

    Setup only: a start that a scan overrun undoes (the runtime's watchdog trips when the shared
    machine stalls the rig thread; module docstring) is repeated, up to 3 times."""
    for _ in range(3):
        if server.service.call(lambda s: s.program.state) == "active":
            return
        code, ack = post(server.url, "estop_release", {}, token)
        assert code == 200 and ack["accepted"], ack
        # the program reads the released e-stop on its next tick: a refused reset is repeated
        wait_for(lambda: post(server.url, "reset", {}, token)[1]["accepted"], "reset", every=0.1)
        for name, args in (("operation", {"mode": operation}), ("enable", {"on": True}),
                           ("pump_start", {})):  # fmt: skip
            code, ack = post(server.url, name, args, token)
            assert code == 200 and ack["accepted"], ack
        state = wait_for(
            lambda: server.service.call(lambda s: s.program.state in ("active", "safe_stop")
                                        and s.program.state),
            "rig ACTIVE",
        )  # fmt: skip
        if state == "active":
            return
    raise AssertionError("the rig did not become ACTIVE: " + str(program_status(server)["state"]))


def command_when_active(server: Any, name: str, args: dict[str, Any], **kw: Any) -> Any:
    """A motion command, the rig restarted first if a watchdog trip stopped it (setup)."""
    for _ in range(3):
        if server.service.call(lambda s: s.program.state) != "active":
            start_rig(server, **kw)
        _, ack = post(server.url, name, args, kw.get("token"))
        if ack["accepted"] or "not active" not in ack["reason"]:
            return ack
    return ack


def joint(st: dict[str, Any], name: str) -> dict[str, Any]:
    return next(j for j in st["joints"] if j["name"] == name)


def alarm_state(server: Any, code: str, source: str) -> str | None:
    for a in program_status(server)["alarms"]:
        if a["code"] == code and a["source"] == source:
            return a["state"]
    return None


def hold(page: Page, selector: str) -> None:
    """Press and keep pressed (pointerdown; no pointerup) on the element's centre, once it is
    enabled (the page enables a control when the status it needs has arrived)."""
    page.wait_for_selector(selector + ":enabled", timeout=WAIT_MS)
    box = page.locator(selector).bounding_box()
    assert box is not None, selector
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()


def estop_on_top(page: Page) -> bool:
    """The e-stop is the element a finger at its centre meets (nothing covers it)."""
    return page.evaluate(
        """() => { const e = document.getElementById('estop'), r = e.getBoundingClientRect();
             return r.width >= 100 && e.contains(document.elementFromPoint(r.x + r.width / 2,
                                                                        r.y + r.height / 2)); }"""
    )


def jog_button(name: str, sign: int) -> str:
    return f'#joints .joint[data-name="{name}"] .jog[data-dir="{sign}"]'


def settled_ref(server: Any, name: str, dwell: float = 0.4, timeout: float = 15.0) -> float:
    """Wait until the joint's reference stops changing (two reads `dwell` s apart agree)."""
    last = [joint(program_status(server), name)["ref_m"]]

    def still() -> bool:
        time.sleep(dwell)
        now = joint(program_status(server), name)["ref_m"]
        same = abs(now - last[0]) < 1e-9
        last[0] = now
        return same

    wait_for(still, f"{name} reference to stop", timeout=timeout, every=0.0)
    return last[0]


def jog_speed(server: Any, name: str) -> float:
    """The actuator's jog speed (m/s or rad/s at full lever) from the rig data set."""
    return server.service.call(
        lambda s: next(a.drive.jog_speed for a in s.program.cfg.actuators if a.name == name)
    )


# ---------------------------------------------------------------------------------- tests
def test_page_loads_and_the_boom_view_moves_when_a_joint_is_jogged(
    live_server: Any, browser: Browser
) -> None:
    server = live_server(speed=5.0, plan=None)
    page, errors = open_page(browser, server.url)
    assert page.get_attribute("#role", "data-role") == "operator"
    assert estop_on_top(page)
    # start-up from the page itself: release, reset, manual, enable, pump
    page.locator("#btn-estop-release").click()
    page.wait_for_selector('#panel-estop[data-level="normal"]', state="attached", timeout=WAIT_MS)
    if page.get_attribute("#btn-enable", "data-on") != "true":  # enabling device: press and hold
        hold(page, "#btn-enable")
        page.wait_for_selector('#ack-last[data-command="enable"][data-accepted="true"]',
                               timeout=WAIT_MS)  # fmt: skip
        page.mouse.up()
        page.wait_for_selector('#btn-enable[data-on="true"]', timeout=WAIT_MS)
    steps = [("#btn-reset", "reset"), ("#btn-manual", "operation"), ("#btn-pump-start", "pump_start")]
    for sel, name in steps:
        # the program reads the released e-stop on its next tick: a refused reset is repeated
        def accepted(sel: str = sel, name: str = name) -> bool:
            page.locator(sel).click()
            ack = f'#ack-last[data-command="{name}"]'
            page.wait_for_selector(ack, timeout=WAIT_MS)
            return page.get_attribute(ack, "data-accepted") == "true"

        wait_for(accepted, f"{name} accepted", every=0.2)
    page.wait_for_selector('#rig-state[data-state="active"]', timeout=WAIT_MS)
    page.wait_for_selector('#operation[data-mode="manual"]', timeout=WAIT_MS)
    assert program_status(server)["operation"] == "manual"
    before_side = page.get_attribute("#boom-side", "points")
    before_top = page.get_attribute("#boom-top", "points")
    x0 = joint(program_status(server), "extension")["x_m"]
    assert before_side and len(before_side.split()) >= 3

    hold(page, jog_button("extension", 1))
    wait_for(lambda: joint(program_status(server), "extension")["x_m"] > x0 + 0.03, "extension out")
    page.wait_for_function(
        "before => document.getElementById('boom-side').getAttribute('points') !== before",
        arg=before_side, timeout=WAIT_MS,
    )  # fmt: skip
    page.mouse.up()  # release stops the jog
    x1 = settled_ref(server, "extension")
    assert x1 > x0 + 0.03
    after_side = page.get_attribute("#boom-side", "points")
    assert after_side != before_side
    # the drawn boom tip moved away from the base (the telescope went out)
    tip0 = [float(v) for v in before_side.split()[-1].split(",")]
    tip1 = [float(v) for v in after_side.split()[-1].split(",")]
    assert math.dist(tip0, tip1) > 0.02
    assert page.get_attribute("#boom-top", "points") is not None and before_top is not None
    # the joint panel shows the new position in mm (converted in the page)
    pos = page.locator('.joint[data-name="extension"] .pos').inner_text()
    assert pos.endswith(" mm") and abs(float(pos.split()[0]) - 1000 * x1) < 20
    assert not errors, errors


def test_an_injected_fault_raises_an_alarm_and_acknowledging_it_changes_its_state(
    live_server: Any, browser: Browser
) -> None:
    server = live_server(speed=5.0, plan=None)
    page, errors = open_page(browser, server.url)
    start_rig(server)
    code, ack = post(
        server.url, "inject_fault", {"actuator": "extension", "kind": "open_wire", "delay_s": 0.0}
    )
    assert code == 200 and ack["accepted"], ack
    row = '#alarms .alarm[data-code="SENSOR_FAULT"][data-source="extension"]'
    page.wait_for_selector(row + '[data-state="UNACK"]', timeout=WAIT_MS)
    assert alarm_state(server, "SENSOR_FAULT", "extension") == "UNACK"
    page.wait_for_selector('.joint[data-name="extension"][data-mode="fault"]', timeout=WAIT_MS)
    assert page.locator(row + " .prio").inner_text() in ("CRITICAL", "HIGH", "MEDIUM", "LOW")
    page.locator(row + " button.ack").click()
    # the condition stays (the wire is still open), so the alarm is acknowledged, not cleared
    page.wait_for_selector(row + '[data-state="ACKED"]', timeout=WAIT_MS)
    assert alarm_state(server, "SENSOR_FAULT", "extension") == "ACKED"
    assert page.locator(row + " button.ack").is_disabled()
    assert not errors, errors


def test_the_estop_stops_motion(live_server: Any, browser: Browser) -> None:
    server = live_server(speed=5.0, plan=None)
    page, errors = open_page(browser, server.url)
    start_rig(server)
    # a long move: every joint to the middle of its range
    q = server.service.call(
        lambda s: 0.5 * (s.program.layout.boom.params.lo + s.program.layout.boom.params.hi)
    ).tolist()
    ack = command_when_active(server, "move_joints", {"q": q, "mode": "sync", "travel_m": None})
    assert ack["accepted"], ack
    wait_for(
        lambda: any(abs(j["valve_V"]) > 0.2 for j in program_status(server)["joints"]),
        "valves open during the move",
    )
    page.locator("#estop").click()
    page.wait_for_selector('#rig-state[data-state="safe_stop"]', timeout=WAIT_MS)
    st = program_status(server)
    assert st["state"] == "safe_stop"
    assert st["move"] is None or st["move"]["state"] != "running"
    wait_for(
        lambda: all(j["valve_V"] == 0.0 for j in program_status(server)["joints"]),
        "every valve neutral",
    )
    assert all(j["mode"] in ("off", "fault") for j in program_status(server)["joints"])
    # the page shows neutral valves and off joints too
    page.wait_for_function(
        "() => [...document.querySelectorAll('#joints .valve')].every("
        "e => /^[+−]0\\.00 V$/.test(e.textContent))",
        timeout=WAIT_MS,
    )
    assert page.locator('#joints .joint[data-mode="off"]').count() >= 7
    assert not errors, errors


def test_a_viewer_cannot_command(live_server: Any, browser: Browser) -> None:
    op, viewer = "op-token-7f3a9c2e51", "view-token-0b8d44e6a2"
    server = live_server(
        speed=5.0, plan=None, tokens={"olga": ("operator", op), "victor": ("viewer", viewer)}
    )
    page, errors = open_page(browser, server.url, token=viewer)
    start_rig(server, token=op)
    assert "token" not in page.url  # the fragment is dropped from the address bar
    assert page.evaluate("sessionStorage.getItem('jumboctl.token')") == viewer
    assert page.get_attribute("#role", "data-role") == "viewer"
    # every command control is disabled and marked read-only; the e-stop is not
    page.wait_for_selector("body.readonly", timeout=WAIT_MS)
    n_cmd = page.locator(".btn.cmd").count()
    assert n_cmd >= 14
    assert page.locator(".btn.cmd:disabled").count() == n_cmd
    assert page.locator(".jog").count() == page.locator(".jog:disabled").count() >= 8
    assert page.locator("#estop").is_enabled()
    page.locator("#login-btn").click()  # the token dialog is open: the e-stop is still on top
    page.wait_for_selector("#login[open]", timeout=WAIT_MS)
    assert estop_on_top(page)
    page.locator("#login-cancel").click()
    before = program_status(server)
    refs = [j["ref_m"] for j in before["joints"]]
    # a forced click (the control re-enabled by hand, then clicked) reaches the server: refused
    page.evaluate("() => { const b = document.getElementById('btn-manual');"
                  " b.disabled = false; b.click(); }")  # fmt: skip
    page.wait_for_selector(
        '#ack-last[data-command="operation"][data-accepted="false"]', timeout=WAIT_MS
    )
    assert "operator" in page.locator("#ack-last").inner_text()
    # a forced jog press over the page's own socket: refused too
    page.evaluate(
        """sel => { const b = document.querySelector(sel); b.disabled = false;
             b.dispatchEvent(new PointerEvent('pointerdown', {bubbles: true})); }""",
        jog_button("extension", 1),
    )
    page.wait_for_selector('#ack-last[data-command="jog"][data-accepted="false"]', timeout=WAIT_MS)
    page.evaluate(
        "sel => document.querySelector(sel).dispatchEvent(new PointerEvent('pointerup'))",
        jog_button("extension", 1),
    )
    # a POST with the viewer's token from the page's origin
    status = page.evaluate(
        """tok => fetch('/api/v1/commands/pump_stop', {method: 'POST',
             headers: {'Authorization': 'Bearer ' + tok, 'Content-Type': 'application/json'},
             body: '{}'}).then(r => r.status)""",
        viewer,
    )
    assert status == 403
    q = program_status(server)["q_measured"]
    code, _ = post(server.url, "move_joints", {"q": q, "mode": "sync"}, viewer)
    assert code == 403
    # nothing moved, nothing changed
    after = program_status(server)
    assert after["state"] == "active" and after["operation"] == "auto"
    assert after["pump"]["state"] == "running"
    assert after["move"] is None
    assert all(abs(j["ref_m"] - r) < 1e-6 for j, r in zip(after["joints"], refs, strict=True))
    # the stop function is available at every station: the viewer's e-stop works
    page.locator("#estop").click()
    page.wait_for_selector('#rig-state[data-state="safe_stop"]', timeout=WAIT_MS)
    assert server.service.call(lambda s: s.program.state) == "safe_stop"
    assert not errors, errors


def test_a_dropped_connection_stops_a_jog(live_server: Any, browser: Browser) -> None:
    # real time: the 0.5 s dead-man is wall time, so the joint's travel after the drop counts
    server = live_server(speed=1.0, plan=None)
    name = "extension"
    v = jog_speed(server, name)

    # (a) the page hangs with its socket open: no jog, no heartbeat -> the dead-man stops the jog
    page, _ = open_page(browser, server.url)
    start_rig(server, operation="manual")
    x0 = joint(program_status(server), name)["ref_m"]
    hold(page, jog_button(name, 1))
    wait_for(lambda: joint(program_status(server), name)["ref_m"] > x0 + 0.01, "jog running")
    page.evaluate("setTimeout(() => { for (;;) {} }, 0)")  # the page's script never runs again
    x_drop = joint(program_status(server), name)["ref_m"]
    x_stop = settled_ref(server, name)
    # the travel after the drop: the 0.5 s dead-man + a tick + 0.35 s of slack at full lever
    # (a jog that went on would run to the stroke's end, ~20 s away; the program's own
    # backup expiry, 2 x 0.5 s, would give 1.0 s)
    assert x_stop - x_drop < v * DROP_TRAVEL_S, (x_drop, x_stop, v)
    assert joint(program_status(server), name)["mode"] == "manual"
    page.context.close()

    # (b) the page's connection closes (context goes offline, then the page is gone):
    # the server stops every jog of that socket
    page, _ = open_page(browser, server.url)
    start_rig(server, operation="manual")  # (again, if a scan overrun stopped it)
    x0 = joint(program_status(server), name)["ref_m"]
    hold(page, jog_button(name, -1))
    wait_for(lambda: joint(program_status(server), name)["ref_m"] < x0 - 0.01, "jog back running")
    page.context.set_offline(True)
    page.close()
    x_drop = joint(program_status(server), name)["ref_m"]
    x_stop = settled_ref(server, name)
    assert x_drop - x_stop < v * DROP_TRAVEL_S, (x_drop, x_stop, v)
    page.context.close()


def test_a_hole_can_be_selected_and_reached(live_server: Any, browser: Browser) -> None:
    shot = os.environ.get("JUMBOCTL_SCREENSHOT")
    # for the screenshot's round, drilling waits a tenth of the model's time (demonstration)
    server = live_server(speed=5.0, drill_time_scale=0.1 if shot else 1.0)
    page, errors = open_page(browser, server.url)
    start_rig(server)
    plan = get(server.url, "plan")
    collar = snapshot(server.url)["boom"]["collar_base_m"]
    # the nearest reachable hole the boom is not already at
    cands = [
        h for h in plan["holes"]
        if h["reachable"] and math.dist(h["collar_base_m"], collar) > 0.3
    ]  # fmt: skip
    hole = min(cands, key=lambda h: math.dist(h["collar_base_m"], collar))["hole_id"]
    sel = f'#face-holes .hole[data-hole="{hole}"]'
    page.locator(sel).tap()
    page.wait_for_selector(sel + '[data-selected="true"]', timeout=WAIT_MS)
    assert page.locator("#selected-hole").inner_text() == hole
    assert page.locator('#face-holes .hole[data-selected="true"]').count() == 1
    assert snapshot(server.url)["selected_hole"] == hole
    page.locator("#btn-move-hole").click()
    page.wait_for_selector(
        '#ack-last[data-command="move_to_hole"][data-accepted="true"]', timeout=WAIT_MS
    )
    wait_for(
        lambda: server.service.call(
            lambda s: bool(s.program.moves) and s.program.moves[-1].state == "done"
        ),
        "the move done", timeout=90.0,
    )  # fmt: skip
    page.wait_for_selector(sel + '[data-reached="true"][data-selected="true"]', timeout=WAIT_MS)
    assert page.locator('#face-holes .hole[data-reached="true"]').count() == 1
    if shot:
        save_round_screenshot(server, page, shot)
    assert not errors, errors


def save_round_screenshot(server: Any, page: Page, path: str) -> None:
    """Start the round from the page and save it once holes are in several states."""
    page.locator("#btn-round-start").click()
    ack = '#ack-last[data-command="round_start"]'
    page.wait_for_selector(ack, timeout=WAIT_MS)
    assert page.get_attribute(ack, "data-accepted") == "true", page.locator(ack).inner_text()

    def several() -> bool:
        st = snapshot(server.url).get("round") or {}
        states = set((st.get("holes") or {}).values())
        n_drilled = sum(v == "drilled" for v in (st.get("holes") or {}).values())
        return n_drilled >= 3 and bool(states & {"positioning", "drilling"})

    wait_for(several, "a round with drilled and active holes", timeout=300.0, every=0.2)
    page.wait_for_selector('#face-holes .hole[data-state="drilled"]', timeout=WAIT_MS)
    page.screenshot(path=path)

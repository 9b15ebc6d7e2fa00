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
import re
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from datetime import datetime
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


def open_page(
    browser: Browser,
    url: str,
    token: str | None = None,
    *,
    online: bool = True,
    setup: Callable[[Page], None] | None = None,
) -> tuple[Page, PageErrors]:
    """A 1280x800 touch page on the server, logged in by the URL fragment; with ``online``,
    once its socket is online and the joints are shown. ``setup(page)`` runs before the page
    loads (routes)."""
    ctx = browser.new_context(viewport=VIEWPORT, has_touch=True, device_scale_factor=1)
    page = ctx.new_page()
    errors = PageErrors()
    page.on("pageerror", lambda e: errors.append(str(e)))
    if setup is not None:
        setup(page)
    page.goto(url + "/" + (f"#token={token}" if token else ""))
    if online:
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
    return server.service.snapshot_data  # the runtime's newest snapshot (at most 20 ms old)


def start_rig(server: Any, token: str | None = None, operation: str = "auto") -> None:
    """E-stop released, reset, enabled, pump started: wait until the program is ACTIVE.

    Setup only: a start that a scan overrun undoes (the runtime's watchdog trips when the shared
    machine stalls the rig thread; module docstring) is repeated, up to 5 times."""
    for _ in range(5):
        if server.service.snapshot_data["state"] == "active":
            return
        code, ack = post(server.url, "estop_release", {}, token)
        assert code == 200 and ack["accepted"], ack
        # the program reads the released e-stop on its next tick: a refused reset is repeated
        wait_for(lambda: post(server.url, "reset", {}, token)[1]["accepted"], "reset", every=0.1)
        for name, args in (("operation", {"mode": operation}), ("enable", {"on": True}),
                           ("pump_start", {})):  # fmt: skip
            code, ack = post(server.url, name, args, token)
            assert code == 200, ack
            if not ack["accepted"]:  # tripped again between two commands: start afresh
                assert "safe stop" in ack["reason"] or "not active" in ack["reason"], ack
                break
        else:
            state = wait_for(
                lambda: server.service.snapshot_data["state"] in ("active", "safe_stop")
                and server.service.snapshot_data["state"],
                "rig ACTIVE",
            )  # fmt: skip
            if state == "active":
                return
    raise AssertionError("the rig did not become ACTIVE: " + str(program_status(server)["state"]))


def command_when_active(server: Any, name: str, args: dict[str, Any], **kw: Any) -> Any:
    """A motion command, the rig restarted first if a watchdog trip stopped it (setup)."""
    for _ in range(3):
        if server.service.snapshot_data["state"] != "active":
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


def press_jog(page: Page, server: Any, name: str, sign: int) -> float:
    """Rig ACTIVE in MANUAL, the page's jog button pressed and held until the joint's reference
    moves 10 mm; returns the reference before. Setup only: a press that a scan overrun's safe
    stop undid is repeated (up to 3 times); a jog that does not run on an active rig fails."""
    for _ in range(3):
        start_rig(server, operation="manual")
        x0 = joint(program_status(server), name)["ref_m"]
        hold(page, jog_button(name, sign))
        try:
            wait_for(lambda x0=x0: sign * (joint(program_status(server), name)["ref_m"] - x0)
                     > 0.01, f"jog of {name} running", timeout=10.0)  # fmt: skip
            return x0
        except AssertionError:
            page.mouse.up()
            if server.service.snapshot_data["state"] == "active":
                raise
    raise AssertionError(f"the jog of {name} never ran (the rig kept stopping)")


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
    from jumboctl.rig import load_rig

    cfg, _ = load_rig(server.service.cfg.rig)
    return next(a.drive.jog_speed for a in cfg.actuators if a.name == name)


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
    steps = [
        ("#btn-reset", "reset"),
        ("#btn-manual", "operation"),
        ("#btn-pump-start", "pump_start"),
    ]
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
    from jumboctl.boom import load_boom

    p = load_boom().params
    q = (0.5 * (p.lo + p.hi)).tolist()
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
    assert server.service.snapshot_data["state"] == "safe_stop"
    assert not errors, errors


def test_a_dropped_connection_stops_a_jog(live_server: Any, browser: Browser) -> None:
    # real time: the 0.5 s dead-man is wall time, so the joint's travel after the drop counts
    server = live_server(speed=1.0, plan=None)
    name = "extension"
    v = jog_speed(server, name)

    # (a) the page hangs with its socket open: no jog, no heartbeat -> the dead-man stops the jog
    page, _ = open_page(browser, server.url)
    press_jog(page, server, name, 1)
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
    press_jog(page, server, name, -1)
    page.context.set_offline(True)
    page.close()
    x_drop = joint(program_status(server), name)["ref_m"]
    x_stop = settled_ref(server, name)
    assert x_drop - x_stop < v * DROP_TRAVEL_S, (x_drop, x_stop, v)
    page.context.close()


def test_a_hole_can_be_selected_and_reached(live_server: Any, browser: Browser) -> None:
    shot = os.environ.get("JUMBOCTL_SCREENSHOT")
    # for the screenshot's round, drilling waits a tenth of the model's time (demonstration)
    server = live_server(speed=5.0, drill_time_scale=0.1 if shot else 1.0,
                         drill_model="side" if shot else "rig")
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
    for _ in range(3):
        click_until_accepted(page, server, "#btn-move-hole", "move_to_hole")
        end = wait_for(
            lambda: (server.service.snapshot_data["last_move"] or {}).get("state")
            in ("done", "aborted") and server.service.snapshot_data["last_move"]["state"],
            "the move ended", timeout=90.0,
        )  # fmt: skip
        if end == "done":
            break
        # setup: only a scan overrun's safe stop may abort the move (then it is made again)
        assert server.service.snapshot_data["state"] == "safe_stop"
    else:
        raise AssertionError("the move never ran to its end (the rig kept stopping)")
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


# ------------------------------------------------------------------ the cab screen (issue 19.6)
def on_screen(page: Page, selector: str) -> bool:
    """The element lies inside the 1280x800 viewport and a finger at its centre meets it."""
    return page.evaluate(
        """sel => { const e = document.querySelector(sel), r = e.getBoundingClientRect();
             if (r.width < 40 || r.height < 40) return false;
             if (r.left < 0 || r.top < 0 || r.right > innerWidth || r.bottom > innerHeight)
               return false;
             return e.contains(document.elementFromPoint(r.x + r.width / 2,
                                                         r.y + r.height / 2)); }""",
        selector,
    )  # fmt: skip


def command_buttons_all_disabled(page: Page) -> bool:
    n = page.locator(".btn.cmd").count()
    return n >= 14 and page.locator(".btn.cmd:disabled").count() == n


def check_layout(page: Page) -> None:
    """Nothing wider or taller than the screen; the top bar's items end left of the e-stop; the
    controls an operator needs most are on the screen and not covered."""
    size = page.evaluate(
        "() => [document.documentElement.scrollWidth, document.documentElement.scrollHeight]"
    )
    assert size == [VIEWPORT["width"], VIEWPORT["height"]], size
    beyond = page.evaluate(
        """() => { const x = document.getElementById('estop').getBoundingClientRect().left;
             return [...document.getElementById('topbar').children]
               .filter(e => !e.hidden && e.getBoundingClientRect().right > x).map(e => e.id); }"""
    )
    assert beyond == [], beyond
    for sel in ("#btn-ack-all", "#btn-round-abort", "#btn-manual", "#estop", "#btn-stop",
                "#btn-reset", "#login-btn"):  # fmt: skip
        assert on_screen(page, sel), sel


def test_the_layout_holds_at_1280x800_with_the_longest_texts(
    live_server: Any, browser: Browser
) -> None:
    # the longest name a token file allows: the e-stop's state text carries it
    name = ("cab-operator-" + "x" * 64)[:63] + "@"
    tok = "long-name-token-5a1f0c9e3d"
    server = live_server(speed=5.0, tokens={name: ("operator", tok)})
    start_rig(server, token=tok)
    page, errors = open_page(browser, server.url, token=tok)
    for act in ("extension", "tilt", "swing"):  # long alarm texts (text -> action)
        code, ack = post(server.url, "inject_fault",
                         {"actuator": act, "kind": "open_wire", "delay_s": 0.0}, tok)  # fmt: skip
        assert code == 200 and ack["accepted"], ack
    page.wait_for_selector('#alarms .alarm[data-source="swing"]', timeout=WAIT_MS)
    page.locator("#estop").click()
    page.wait_for_selector('#ack-last[data-command="estop"][data-accepted="true"]', timeout=WAIT_MS)
    page.wait_for_selector('#rig-state[data-state="safe_stop"]', timeout=WAIT_MS)
    text = page.get_attribute("#rig-state", "title") or ""
    # the e-stop's text, or the watchdog's when a stall of the shared machine came first
    assert text.startswith("SAFE STOP · ") and len(text) >= 55, text
    assert name in text or "watchdog" in text, text
    assert page.locator("#alarms .alarm").count() >= 3
    check_layout(page)
    assert page.locator("#rig-state").bounding_box()["width"] >= 110  # type: ignore[index]
    assert not errors, errors


def test_a_page_without_a_token_says_so_and_takes_one(live_server: Any, browser: Browser) -> None:
    op, viewer = "op-token-7f3a9c2e51", "view-token-0b8d44e6a2"
    server = live_server(
        speed=5.0, plan=None, tokens={"olga": ("operator", op), "victor": ("viewer", viewer)}
    )
    page, errors = open_page(browser, server.url, online=False)
    page.wait_for_selector("#banner:not([hidden])", timeout=WAIT_MS)
    assert "No token" in page.locator("#banner").inner_text()
    assert "#token=" in page.locator("#banner").inner_text()  # how to enter one
    # no e-stop that the server would refuse: it is disabled and says why
    assert page.locator("#estop").is_disabled()
    assert page.locator("#estop-sub").inner_text().lower() == "no token"
    assert page.get_attribute("#conn", "data-state") == "no access"
    assert command_buttons_all_disabled(page)
    assert httpx.post(f"{server.url}/api/v1/commands/estop", json={}).status_code == 401
    page.wait_for_selector("#login[open]", timeout=WAIT_MS)
    assert estop_on_top(page)
    page.locator("#login-token").fill(op)
    page.locator("#login-ok").click()
    page.wait_for_selector('#conn[data-state="online"]', timeout=WAIT_MS)
    page.wait_for_selector("#estop:enabled", timeout=WAIT_MS)
    page.wait_for_selector("#banner[hidden]", state="attached", timeout=WAIT_MS)
    assert page.get_attribute("#role", "data-role") == "operator"
    assert page.get_attribute("#estop", "data-link") == "up"
    # a token in the fragment of an open page (the address the server prints) is taken, kept
    # in this tab only and removed from the address bar
    page.evaluate("tok => { location.hash = 'token=' + tok; }", viewer)
    page.wait_for_selector('#role[data-role="viewer"]', timeout=WAIT_MS)
    assert "token" not in page.url
    assert page.evaluate("sessionStorage.getItem('jumboctl.token')") == viewer
    page.wait_for_selector("#estop:enabled", timeout=WAIT_MS)  # a viewer may stop the rig
    assert not errors, errors


class Link:
    """The page's link to the server, routed through the test: ``mute`` drops the server's
    messages on an open socket; ``down`` refuses new sockets and HTTP (the server is gone)."""

    def __init__(self) -> None:
        self.mute = False
        self.down = False
        self.sockets: list[Any] = []

    def setup(self, page: Page) -> None:
        page.route_web_socket(re.compile(r"/api/v1/ws$"), self._socket)
        page.route(re.compile(r"/api/v1/"), self._http)

    def _socket(self, ws: Any) -> None:
        if self.down:
            ws.close(code=1011, reason="test: server gone")
            return
        srv = ws.connect_to_server()
        srv.on_message(lambda m: None if self.mute else ws.send(m))
        self.sockets.append(ws)

    def _http(self, route: Any) -> None:
        if self.down:
            route.abort("connectionrefused")
        else:
            route.continue_()

    def cut(self) -> None:
        self.down = True
        for ws in self.sockets:
            ws.close(code=1011, reason="test: server gone")
        self.sockets.clear()


def test_a_lost_link_disables_the_page_and_it_reconnects_by_itself(
    live_server: Any, browser: Browser
) -> None:
    server = live_server(speed=5.0, plan=None)
    start_rig(server)
    link = Link()
    page, errors = open_page(browser, server.url, setup=link.setup)
    page.wait_for_selector("#btn-manual:enabled", timeout=WAIT_MS)
    page.wait_for_selector('#latency[data-stale="false"]', timeout=WAIT_MS)

    # (a) the socket stays open but no status comes (a frozen server): stale after 1 s
    link.mute = True
    page.wait_for_selector('#conn[data-state="stale"]', timeout=WAIT_MS)
    assert page.get_attribute("#latency", "data-stale") == "true"
    assert page.locator("#latency").inner_text().startswith("no status")
    assert command_buttons_all_disabled(page)
    assert page.locator(".jog:enabled").count() == 0
    # the e-stop is still tried (both paths), and says the link is stale
    assert page.locator("#estop").is_enabled()
    assert page.get_attribute("#estop", "data-link") == "stale"
    link.mute = False
    page.wait_for_selector('#conn[data-state="online"]', timeout=WAIT_MS)
    page.wait_for_selector("#btn-manual:enabled", timeout=WAIT_MS)

    # (b) the server is gone: socket closed, HTTP refused
    link.cut()
    page.wait_for_selector('#estop[data-link="down"]', timeout=WAIT_MS)
    assert page.locator("#estop").is_disabled()
    assert page.locator("#estop-sub").inner_text().lower() == "no link"
    assert command_buttons_all_disabled(page)
    page.wait_for_selector('#latency[data-stale="true"]', timeout=WAIT_MS)
    page.wait_for_selector("#banner:not([hidden])", timeout=WAIT_MS)
    assert "No link" in page.locator("#banner").inner_text()
    page.wait_for_selector('#conn[data-state^="offline · retry"]', timeout=WAIT_MS)

    # (c) it comes back: the page reconnects by itself, and commands again
    link.down = False
    page.wait_for_selector('#conn[data-state="online"]', timeout=WAIT_MS)
    page.wait_for_selector('#estop[data-link="up"]', timeout=WAIT_MS)
    page.wait_for_selector("#banner[hidden]", state="attached", timeout=WAIT_MS)
    page.wait_for_selector('#latency[data-stale="false"]', timeout=WAIT_MS)
    page.locator("#btn-manual").click()
    page.wait_for_selector(
        '#ack-last[data-command="operation"][data-accepted="true"]', timeout=WAIT_MS
    )
    assert not errors, errors


def test_enable_needs_a_hold_the_stops_are_confirmed_and_jog_needs_manual(
    live_server: Any, browser: Browser
) -> None:
    server = live_server(speed=5.0, plan=None)
    page, errors = open_page(browser, server.url)
    start_rig(server)  # AUTO, enabled, pump running
    page.wait_for_selector('#operation[data-mode="auto"]', timeout=WAIT_MS)
    # in AUTO no jog button looks possible, and the panel says why
    n_jog = page.locator(".jog").count()
    assert n_jog >= 8 and page.locator(".jog:enabled").count() == 0
    assert "MANUAL" in page.locator("#jog-note").inner_text()
    page.locator("#btn-manual").click()
    page.wait_for_selector('#operation[data-mode="manual"]', timeout=WAIT_MS)

    def jogs_enabled() -> bool:
        start_rig(server, operation="manual")  # setup: undo a scan overrun's safe stop
        return bool(page.evaluate("() => document.querySelectorAll('.jog:enabled').length")
                    == n_jog)  # fmt: skip

    wait_for(jogs_enabled, "every jog button enabled in MANUAL", every=0.2)

    # the enabling device: a tap does not switch it; it shows its state and what a hold does
    page.wait_for_selector('#btn-enable[data-on="true"]', timeout=WAIT_MS)
    assert "ENABLED" in page.locator("#enable-state").inner_text()
    assert "hold" in page.locator("#enable-hint").inner_text()
    page.locator("#btn-enable").click()
    page.wait_for_selector('#ack-last[data-level="note"]', timeout=WAIT_MS)
    assert "hold" in page.locator("#ack-last").inner_text()
    assert snapshot(server.url)["panel"]["enable"] is True
    hold(page, "#btn-enable")
    page.wait_for_selector('#ack-last[data-command="enable"][data-accepted="true"]',
                           timeout=WAIT_MS)  # fmt: skip
    page.mouse.up()
    page.wait_for_selector('#btn-enable[data-on="false"]', timeout=WAIT_MS)
    wait_for(lambda: snapshot(server.url)["panel"]["enable"] is False, "enable off")

    # Pump stop asks first: Cancel keeps the pump running, Stop pump stops it
    page.locator("#btn-pump-stop").click()
    page.wait_for_selector("#confirm[open]", timeout=WAIT_MS)
    assert "pump" in page.locator("#confirm-title").inner_text().lower()
    assert estop_on_top(page)  # the confirmation never covers the e-stop
    page.locator("#confirm-cancel").click()
    page.wait_for_selector("#confirm:not([open])", state="attached", timeout=WAIT_MS)
    assert page.get_attribute("#ack-last", "data-command") == "enable"  # nothing sent
    page.locator("#btn-pump-stop").click()
    page.locator("#confirm-ok").click()
    page.wait_for_selector('#ack-last[data-command="pump_stop"][data-accepted="true"]',
                           timeout=WAIT_MS)  # fmt: skip
    wait_for(lambda: program_status(server)["pump"]["state"] != "running", "pump stopped")
    assert not errors, errors


def click_until_accepted(page: Page, server: Any, selector: str, name: str) -> None:
    """Click a command button until its ack is accepted; a refusal because a scan overrun put
    the rig in safe stop (module docstring) restarts the rig first (setup, up to 3 times)."""
    start_rig(server)
    for _ in range(3):
        # forget the last ack shown, so that the wait below sees this click's
        page.evaluate("() => { document.getElementById('ack-last').dataset.command = ''; }")
        page.locator(selector).click()
        ack = f'#ack-last[data-command="{name}"]'
        page.wait_for_selector(ack, timeout=WAIT_MS)
        if page.get_attribute(ack, "data-accepted") == "true":
            return
        reason = page.locator(ack).inner_text()
        assert "not active" in reason, reason
        start_rig(server)
    raise AssertionError(f"{name} not accepted")


CLOCK = re.compile(r"^\d\d:\d\d:\d\d$")


def near_now(clock: str, slack_s: float = 120.0) -> bool:
    """A page's HH:MM:SS is within slack_s of this machine's local time (modulo a day)."""
    h, m, sec = (int(v) for v in clock.split(":"))
    now = datetime.now()
    d = abs((h * 3600 + m * 60 + sec) - (now.hour * 3600 + now.minute * 60 + now.second))
    return min(d, 86400 - d) <= slack_s


def test_the_cab_screen_shows_the_rounds_progress_history_and_trends(
    live_server: Any, browser: Browser
) -> None:
    server = live_server(speed=5.0, drill_time_scale=0.1, drill_model="side")
    page, errors = open_page(browser, server.url)
    click_until_accepted(page, server, "#btn-round-start", "round_start")

    def a_hole_done() -> bool:
        # setup: a scan overrun's safe stop pauses the round (operator 'hmi'): restart, resume
        if (snapshot(server.url).get("round") or {}).get("state") == "paused":
            start_rig(server)
            post(server.url, "round_resume")
        return int(page.get_attribute("#round-progress", "data-done") or 0) >= 1

    wait_for(a_hole_done, "a hole done, shown in the page", timeout=180.0, every=0.2)
    n = len(get(server.url, "plan")["holes"])
    text = page.locator("#round-progress").inner_text()
    m = re.match(r"^(\d+) of (\d+) done", text)
    assert m and int(m.group(2)) == n and int(m.group(1)) >= 1, text
    for part in (" left", "elapsed ", " to go", "next "):
        assert part in text, (part, text)

    # the holes view: each drilled hole's collar error, as the round gives it
    page.locator("#tab-holes").click()
    row = page.locator('#holes-body tr[data-state="drilled"]').first
    row.wait_for(timeout=WAIT_MS)
    hid = row.get_attribute("data-hole")
    shown = row.locator("td").nth(4).inner_text()
    err = snapshot(server.url)["round"]["collar_error_m"][hid]
    assert shown.endswith(" mm") and abs(float(shown.split()[0]) - 1000 * err) <= 0.051, shown
    assert "collar error mean" in page.locator("#holes-summary").inner_text()

    # the history view (GET /log): the page's own round start, at a clock time
    page.locator("#tab-history").click()
    page.wait_for_function(
        "() => [...document.querySelectorAll('#history-body tr')].some("
        "r => r.textContent.includes('round_start: accepted'))",
        timeout=WAIT_MS,
    )
    first = page.locator("#history-body tr td").first.inner_text()
    assert CLOCK.match(first) and near_now(first), first

    # Abort asks first: Cancel keeps the round, Abort round ends it
    page.locator("#btn-round-abort").click()
    page.wait_for_selector("#confirm[open]", timeout=WAIT_MS)
    page.locator("#confirm-cancel").click()
    page.wait_for_selector("#confirm:not([open])", state="attached", timeout=WAIT_MS)
    assert snapshot(server.url)["round"]["state"] in ("running", "paused")  # not aborted
    page.locator("#btn-round-abort").click()
    page.locator("#confirm-ok").click()
    page.wait_for_selector('#round-line[data-state="aborted"]', timeout=WAIT_MS)

    # trends: supply pressure, and the joint a tap on its row chooses
    assert len((page.get_attribute("#trend-p polyline", "points") or "").split()) >= 5
    page.locator('.joint[data-name="tilt"] .jsel').click()
    page.wait_for_selector('.joint[data-name="tilt"][data-trend="true"]', timeout=WAIT_MS)
    assert page.locator("#trend-j-name").inner_text().startswith("tilt")
    assert len((page.get_attribute("#trend-j polyline", "points") or "").split()) >= 5

    # alarm times are clock times
    code, ack = post(
        server.url, "inject_fault", {"actuator": "tilt", "kind": "open_wire", "delay_s": 0.0}
    )
    assert code == 200 and ack["accepted"], ack
    t = page.locator('#alarms .alarm[data-source="tilt"] .time')
    t.wait_for(timeout=WAIT_MS)
    assert CLOCK.match(t.inner_text()) and near_now(t.inner_text()), t.inner_text()
    assert not errors, errors


def test_who_holds_control_decides_which_commands_the_page_offers(
    live_server: Any, browser: Browser
) -> None:
    """The runtime's control location, seen and used from the page (the cab) while another
    operator (remote, over HTTP) takes it, asks for it and is handed it."""
    cab, remote = "cab-token-0123456789abcdef", "remote-token-0123456789abcd"
    # a long control_timeout: on a loaded machine the steps below may outlast the default 10 s,
    # and a holder silent that long yields control without a hand-over (tests/runtime tests that)
    server = live_server(speed=5.0, plan=None, control_timeout=600.0,
                         tokens={"olga": ("operator", cab, "cab"),
                                 "rita": ("operator", remote, "remote")})  # fmt: skip
    page, errors = open_page(browser, server.url, token=cab)
    page.wait_for_selector('#control-panel[data-managed="true"]', timeout=WAIT_MS)
    assert "nobody" in page.locator("#ctl-holder").inner_text()
    page.wait_for_selector("#btn-manual:enabled", timeout=WAIT_MS)  # the first command takes it

    # another station takes control: no command but the stops; Take control is offered
    code, ack = post(server.url, "control_take", {}, remote)
    assert code == 200 and ack["accepted"], ack
    page.wait_for_selector('#control-panel[data-holder="remote"][data-mine="false"]',
                           timeout=WAIT_MS)  # fmt: skip
    assert "remote (rita)" in page.locator("#ctl-holder").inner_text()
    page.wait_for_selector("#btn-manual:disabled", timeout=WAIT_MS)
    assert page.get_attribute("#btn-manual", "title") == "control is held by remote (rita)"
    assert page.get_attribute(jog_button("extension", 1), "title") == (
        "control is held by remote (rita)"
    )
    for sel in ("#estop", "#btn-stop", "#btn-ctl-take"):
        assert page.locator(sel).is_enabled(), sel
    assert page.locator("#btn-ctl-release").is_disabled()
    # a forced command from the page is refused by the runtime, named
    code, ack = post(server.url, "operation", {"mode": "manual"}, cab)
    assert code == 409 and "remote (rita)" in ack["detail"]

    # the cab asks; the holder hands over: commands come alive on the page
    page.locator("#btn-ctl-take").click()
    page.wait_for_selector('#ack-last[data-command="control_take"]', timeout=WAIT_MS)
    wait_for(lambda: (server.service.snapshot_data["control"]["request"] or {}).get("name")
             == "olga", "the hand-over request")  # fmt: skip
    code, ack = post(server.url, "control_accept", {}, remote)
    assert code == 200 and ack["accepted"], ack
    page.wait_for_selector('#control-panel[data-mine="true"]', timeout=WAIT_MS)
    page.wait_for_selector("#btn-manual:enabled", timeout=WAIT_MS)
    assert page.locator("#btn-ctl-release").is_enabled()
    assert page.locator("#btn-ctl-take").is_disabled()

    # the remote operator asks: Hand over and Refuse are offered, with the time left
    code, ack = post(server.url, "control_take", {}, remote)
    assert code == 200 and ack["accepted"], ack
    page.wait_for_selector("#btn-ctl-accept:enabled", timeout=WAIT_MS)
    assert page.locator("#btn-ctl-refuse").is_enabled()
    assert "remote (rita) asks for control" in page.locator("#ctl-request").inner_text()
    page.locator("#btn-ctl-accept").click()
    page.wait_for_selector('#ack-last[data-command="control_accept"]', timeout=WAIT_MS)
    wait_for(lambda: server.service.snapshot_data["control"]["holder"] == "remote",
             "control at the remote station")  # fmt: skip
    page.wait_for_selector('#control-panel[data-holder="remote"][data-mine="false"]',
                           timeout=WAIT_MS)  # fmt: skip
    assert not errors, errors


def test_the_page_works_beside_a_cpu_hog(live_server: Any, browser: Browser) -> None:
    # two busy loops on the 2-core machine, bounded (each ends itself after 120 s and is
    # killed when the test ends)
    hog = "import time\nt = time.monotonic() + 120.0\nwhile time.monotonic() < t:\n    pass\n"
    hogs = [subprocess.Popen([sys.executable, "-c", hog]) for _ in range(2)]
    try:
        server = live_server(speed=5.0, plan=None)
        page, errors = open_page(browser, server.url)
        start_rig(server)
        page.locator("#btn-manual").click()
        page.wait_for_selector(
            '#ack-last[data-command="operation"][data-accepted="true"]', timeout=WAIT_MS
        )
        page.wait_for_selector('#operation[data-mode="manual"]', timeout=WAIT_MS)
        page.wait_for_selector('#latency[data-stale="false"]', timeout=WAIT_MS)
        check_layout(page)
        page.locator("#estop").click()
        page.wait_for_selector(
            '#ack-last[data-command="estop"][data-accepted="true"]', timeout=WAIT_MS
        )
        page.wait_for_selector('#rig-state[data-state="safe_stop"]', timeout=WAIT_MS)
        assert server.service.snapshot_data["state"] == "safe_stop"
        assert all(h.poll() is None for h in hogs)  # the hogs ran the whole time
        assert not errors, errors
    finally:
        for h in hogs:
            h.kill()
            h.wait(10)


# ------------------------------------------------------------------------- the 3D view (23.7)
def test_the_3d_view_renders_and_its_kinematics_match_the_servers(
    live_server: Any, browser: Browser
) -> None:
    """The 3D tab loads the vendored three.js on demand, draws the boom, face and holes, and its
    JavaScript kinematics puts the bit where the server does (the snapshot: 1 mm; jumboctl's
    fk at random poses: 1 um). With JUMBOCTL_SCREENSHOT_3D=<path> it saves the view mid-round
    (docs/img/hmi3d.png is made that way)."""
    import numpy as np

    from jumboctl.boom import fk, load_boom

    shot = os.environ.get("JUMBOCTL_SCREENSHOT_3D")
    server = live_server(speed=5.0, drill_time_scale=0.1 if shot else 1.0,
                         drill_model="side" if shot else "rig")
    page, errors = open_page(browser, server.url)
    loaded = "() => performance.getEntriesByType('resource').some(e => e.name.includes('three'))"
    assert not page.evaluate(loaded)  # three.js waits for the tab
    if shot:
        start_rig(server)
        save_round_screenshot(server, page, shot + ".2d.png")
    page.locator("#tab-3d").click()
    page.wait_for_function(
        "() => { const s = window.jumboctl3D.stats(); return s.rendered > 0 || s.error; }",
        timeout=WAIT_MS,
    )
    st = page.evaluate("window.jumboctl3D.stats()")
    assert st["error"] is None and st["booms"] == 1, st
    assert st["holes"] == len(get(server.url, "plan")["holes"]) > 0
    assert page.evaluate(loaded)
    box = page.locator("#view3d").bounding_box()
    assert box is not None and box["width"] > 400 and box["height"] > 250, box
    assert page.evaluate("window.jumboctl3D.drawnPixels()") > 0.05 * box["width"] * box["height"]
    tip = page.evaluate("window.jumboctl3D.checkTip()")
    assert math.dist(tip["js"], tip["server"]) < 1e-3, tip
    boom, rng = load_boom(), np.random.default_rng(3)
    for _ in range(5):
        q, travel = rng.uniform(boom.lo, boom.hi), float(rng.uniform(0.0, boom.params.drill[3]))
        js = page.evaluate("([q, t]) => window.jumboctl3D.fk(0, q, t)", [q.tolist(), travel])
        assert math.dist(js, fk(boom, q, travel).bit) < 1e-6
    check_layout(page)
    if shot:
        page.wait_for_timeout(500)
        page.screenshot(path=shot)
    page.locator("#tab-face").click()  # the 2D views stay
    assert page.locator("#face-holes .hole").count() == st["holes"]
    assert page.get_attribute("#boom-side", "points")
    assert not errors, errors


def test_the_3d_view_draws_every_boom_of_a_carrier(
    live_server: Any, browser: Browser, tmp_path: Any
) -> None:
    """A carrier runtime (two booms, issue 23): the 3D view draws both booms, the carrier body
    and the holes; each boom's bit, drawn from its joints in the snapshot's ``booms``, is where
    jumboctl's kinematics puts it (placed by the boom's mount in boom 0's frame; 1 um at the
    same joints); the page offers a boom selector."""
    import numpy as np

    from jumboctl.boom import fk, load_boom
    from jumboctl.plan import example_plan, plan_json_text

    p = example_plan()
    f = tmp_path / "small.json"
    f.write_text(plan_json_text(p.with_holes(p.holes[::8])), encoding="utf-8")
    server = live_server(speed=2.0, plan=str(f), carrier="two_boom", drill_model="side",
                         allocation="split")  # fmt: skip
    page, errors = open_page(browser, server.url)
    page.wait_for_selector("#boom-select:not([hidden])", timeout=WAIT_MS)
    assert page.locator("#boom-select option").count() == 2
    page.locator("#tab-3d").click()
    page.wait_for_function(
        "() => { const s = window.jumboctl3D.stats(); return s.rendered > 0 || s.error; }",
        timeout=WAIT_MS,
    )
    st = page.evaluate("window.jumboctl3D.stats()")
    assert st["error"] is None and st["booms"] == 2 and st["body"], st
    assert st["holes"] == len(get(server.url, "plan")["holes"]) == 6
    tips = page.evaluate("window.jumboctl3D.tips()")
    booms = snapshot(server.url)["booms"]  # the booms stand still (no command was sent)
    geo = get(server.url, "boom/geometry")["booms"]
    boom = load_boom()
    for i, (tip, b, g) in enumerate(zip(tips, booms, geo, strict=True)):
        q, travel = np.asarray(b["q_measured"]), max(0.0, b["travel_measured_m"])
        want = np.asarray(g["base_T"]) @ [*fk(boom, q, travel).bit, 1.0]
        assert math.dist(tip, want[:3]) < 0.01, (tip, want)  # a newer snapshot: sensor noise
        js = page.evaluate("([i, q, t]) => window.jumboctl3D.fk(i, q, t)", [i, q.tolist(), travel])
        assert math.dist(js, want[:3]) < 1e-6, (js, want)  # the same joints: the same bit
    assert abs(tips[0][1] - tips[1][1]) > 1.0  # side by side, 1.6 m apart at the mounts
    shot = os.environ.get("JUMBOCTL_SCREENSHOT_3D_CARRIER")
    if shot:  # the view as drawn (a look by eye; nothing is asserted on it)
        page.wait_for_timeout(500)
        page.screenshot(path=shot)
    assert not errors, errors


def _points(s: str | None) -> list[tuple[float, float]]:
    """An SVG polyline's points ("x,y x,y ...")."""
    return [(float(a), float(b)) for a, b in (p.split(",") for p in (s or "").split())]


def _same_line(page_pts: list[tuple[float, float]], pts: list[list[float]], ax: int) -> bool:
    """The page's polyline (x, -coordinate ax) is the boom's points (1 cm: a newer snapshot)."""
    want = [(p[0], -p[ax]) for p in pts]
    return len(page_pts) == len(want) and all(
        math.dist(a, b) < 0.01 for a, b in zip(page_pts, want, strict=True))


def test_the_joint_panel_and_the_2d_views_follow_the_boom_selector(
    live_server: Any, browser: Browser
) -> None:
    """A carrier runtime (two booms, issue 23): the joint panel shows the selected boom's
    joints (a sensor fault injected into boom 1 over HTTP shows on its row only with boom 1
    selected; its alarm's Ack acknowledges it on boom 1); the 2D views draw the selected boom in
    full and the other as a grey line, each at its points in the snapshot's booms[i].boom (boom
    0's base frame, the plan view's); the panel's jog button jogs the selected boom."""
    server = live_server(speed=2.0, plan=None, carrier="two_boom", drill_model="side")
    page, errors = open_page(browser, server.url)
    page.wait_for_selector("#boom-select:not([hidden])", timeout=WAIT_MS)
    code, ack = post(server.url, "inject_fault", {"actuator": "extension", "kind": "open_wire",
                                                  "boom": 7})  # fmt: skip
    assert code == 422 and "allowed 0..1" in ack["detail"], ack
    code, ack = post(server.url, "inject_fault", {"actuator": "extension", "kind": "open_wire",
                                                  "boom": 1})  # fmt: skip
    assert code == 200 and ack["accepted"] and "boom 1 (right)" in ack["reason"], ack

    def ext(i: int) -> dict[str, Any]:
        return joint(snapshot(server.url)["booms"][i], "extension")

    wait_for(lambda: ext(1)["mode"] == "fault", "boom 1's extension in fault")
    assert ext(0)["mode"] != "fault"
    row = '#joints .joint[data-name="extension"]'
    assert page.text_content("#joints-boom") == "boom 0: left"
    assert page.get_attribute(row, "data-mode") != "fault"
    booms = snapshot(server.url)["booms"]  # the booms stand still (no motion command)
    assert _same_line(_points(page.get_attribute("#boom-side", "points")),
                      booms[0]["boom"]["points_base_m"], 2)  # fmt: skip
    assert page.locator("#top-others polyline").count() == 1
    assert _same_line(_points(page.get_attribute('#top-others polyline[data-boom="1"]', "points")),
                      booms[1]["boom"]["points_base_m"], 1)  # fmt: skip
    # the alarm names its boom; its Ack acknowledges it on that boom
    ack_btn = '#alarms button.ack[data-code="SENSOR_FAULT"][data-source="extension"]'
    page.wait_for_selector(ack_btn + '[data-boom="1"]:enabled', timeout=WAIT_MS)
    page.locator(ack_btn).click()
    wait_for(lambda: [(a["boom"], a["state"]) for a in snapshot(server.url)["alarms"]
                      if a["code"] == "SENSOR_FAULT"] == [("right", "ACKED")], "the alarm acked")
    page.select_option("#boom-select", "1")
    page.wait_for_selector(row + '[data-mode="fault"]', timeout=WAIT_MS)
    assert page.text_content("#joints-boom") == "boom 1: right"
    assert "sensor" in (page.text_content(row + " .fault") or "")
    top = _points(page.get_attribute("#boom-top", "points"))
    assert _same_line(top, booms[1]["boom"]["points_base_m"], 1)
    assert min(y for _, y in top) > 1.0  # boom 1 stands 1.6 m to the right (y < 0: -y > 0)
    assert _same_line(_points(page.get_attribute('#side-others polyline[data-boom="0"]', "points")),
                      booms[0]["boom"]["points_base_m"], 2)  # fmt: skip
    # the panel's jog button jogs the selected boom's actuator (swing of boom 1, to the right,
    # away from boom 0), and its release ends that jog
    post(server.url, "clear_fault", {"actuator": "extension", "boom": 1})
    start_rig(server, operation="manual")

    def swing(i: int) -> float:
        return float(joint(snapshot(server.url)["booms"][i], "swing")["ref_m"])

    x0 = [swing(0), swing(1)]
    hold(page, jog_button("swing", -1))
    wait_for(lambda: x0[1] - swing(1) > 0.01, "boom 1's swing jogged from the page")
    page.mouse.up()
    wait_for(lambda: snapshot(server.url)["booms"][1]["jog"] == {}, "the jog of boom 1 ended")
    assert abs(swing(0) - x0[0]) < 1e-6  # boom 0 was not jogged
    assert not errors, errors

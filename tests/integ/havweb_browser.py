#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# The browser half of tests/integ/havweb_browser.sh: headless chromium through chromedriver,
# allowed to reach 127.0.0.1 only. Exit 0 when every check passed, 1 at the first failure.
import argparse
import json
import os
import signal
import subprocess
import sys
import time
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from havweb_chrome import chrome, measure_fleet  # noqa: E402

from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys

ap = argparse.ArgumentParser()
ap.add_argument("--port", type=int, required=True)
ap.add_argument("--a8", type=float, required=True, help="rig-1's A(8) as havctl read it")
ap.add_argument("--tmp", required=True, help="the test's temporary folder")
ap.add_argument("--havweb", required=True)
ap.add_argument("--havreplay", required=True)
ap.add_argument("--recording", required=True)
ap.add_argument("--config", required=True, help="havweb's config (its user file)")
ap.add_argument("--sup", required=True, help="NAME:PASSWORD of a supervisor")
ap.add_argument("--viewer", required=True, help="NAME:PASSWORD of a viewer")
ap.add_argument("--fleetfeed", required=True, help="tests' fleetfeed (50 devices at 10 Hz)")
ap.add_argument("--db", required=True, help="havfleet's record store")
ap.add_argument("--fleet-pid", type=int, required=True, help="havfleet's, killed for the timeout")
a = ap.parse_args()
BASE = "http://127.0.0.1:%d" % a.port
SHOTS = os.path.join(a.tmp, "shots")
console = []


def check(cond, what):
    if not cond:
        print("FAIL:", what, flush=True)
        raise SystemExit(1)
    print("ok:", what, flush=True)


def wait(fn, seconds, step=0.02):
    """fn() until it returns something true, at most seconds; its last value."""
    end = time.monotonic() + seconds
    while True:
        try:
            v = fn()
        except Exception:  # an element not there yet, a stale one, a refused fetch
            v = None
        if v or time.monotonic() > end:
            return v
        time.sleep(step)


def api_a8():
    doc = json.loads(urllib.request.urlopen(BASE + "/api/devices", timeout=2).read())
    return {d["id"]: d for d in doc["devices"]}["rig-1"]["a8"]


def start_havweb():
    log = open(os.path.join(a.tmp, "web.log"), "a")
    p = subprocess.Popen([a.havweb, "--config", a.config, "--listen", "127.0.0.1:%d" % a.port,
                          "--duration", "100"],
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
    with open(os.path.join(a.tmp, "web.pid"), "w") as f:
        f.write(str(p.pid))
    return p


def login(d, who):
    name, pw = who.split(":", 1)
    d.get(BASE + "/login")
    d.find_element(By.ID, "user").send_keys(name)
    d.find_element(By.ID, "password").send_keys(pw)
    d.find_element(By.ID, "submit").click()
    check(wait(lambda: d.current_url == BASE + "/alerts", 10), "%s logs in on the form" % name)
    check(wait(lambda: ("as " + name) in d.find_element(By.ID, "session").text, 5),
          "the alerts page says who is logged in: " + d.find_element(By.ID, "session").text)


def logout(d):
    d.get(BASE + "/login")
    b = wait(lambda: d.find_element(By.ID, "logout").is_displayed() and
             d.find_element(By.ID, "logout"), 5)
    check(b, "a Log out button")
    b.click()
    check(wait(lambda: d.find_element(By.ID, "who").text == "Not logged in.", 5), "logged out")


# a fetch from the page's console: POST /api/ack with the session's own CSRF token
FORGE = """
const done = arguments[arguments.length - 1];
fetch('/api/session').then((r) => r.json()).then((s) => fetch('/api/ack', {
    method: 'POST', headers: {'X-CSRF-Token': s.csrf || ''},
    body: new URLSearchParams({alert_id: arguments[0]})})).then((r) => done(r.status),
    (e) => done(String(e)));
"""


def drain_console(d):
    for e in d.get_log("browser"):
        console.append(e)


d = chrome(a.tmp)
stream = None
try:
    # --- the fleet page: rig-1's row with havctl's A(8) ---
    d.get(BASE + "/")
    cell_css = 'tr[data-id="rig-1"] td.c-a8'
    txt = wait(lambda: d.find_element(By.CSS_SELECTOR, cell_css).text not in ("", "–") and
               d.find_element(By.CSS_SELECTOR, cell_css).text, 10)
    check(txt, "the fleet page shows rig-1's A(8) (%r)" % txt)
    check(abs(float(txt) - a.a8) <= max(0.01 * a.a8, 0.0005),
          "the cell's A(8) %s is havctl's %.6f within 1 %% (3 decimals shown)" % (txt, a.a8))
    check(d.find_element(By.CSS_SELECTOR, 'tr[data-id="rig-1"] th a').text == "rig-1",
          "the device cell names rig-1")
    check(not d.find_elements(By.CSS_SELECTOR, 'tr[data-id="drill-x"]'),
          "a device only a partial names (drill-x) is not in the fleet")
    check(d.find_element(By.ID, "banner").is_displayed() is False, "no banner while connected")
    # sortable by keyboard: a header is a button; Enter sorts and aria-sort says so
    th = d.find_element(By.CSS_SELECTOR, '#fleet th[data-k="a8"]')
    th.find_element(By.TAG_NAME, "button").send_keys(Keys.ENTER)
    check(th.get_attribute("aria-sort") == "ascending", "Enter on the A(8) header sorts ascending")
    th.find_element(By.TAG_NAME, "button").send_keys(Keys.ENTER)
    check(th.get_attribute("aria-sort") == "descending", "again: descending")
    # the filter, with its label
    f = d.find_element(By.ID, "filter")
    check(d.find_element(By.CSS_SELECTOR, 'label[for="filter"]').text, "the filter has a label")
    f.send_keys("no-such-device")
    check(wait(lambda: not d.find_element(By.CSS_SELECTOR, 'tr[data-id="rig-1"]').is_displayed(), 2),
          "the filter hides rig-1")
    f.clear()
    f.send_keys("rig")
    check(wait(lambda: d.find_element(By.CSS_SELECTOR, 'tr[data-id="rig-1"]').is_displayed(), 2),
          "the filter shows it again")

    # --- a rogue writer's markup: text in the cell, no element made, no script run ---
    # (as havweb escapes it: a backslash before each double quote)
    HTML_DEV = "<img src=x onerror=\\\"document.title='pwned'\\\">"
    cell = wait(lambda: [c for c in d.find_elements(By.CSS_SELECTOR, "#fleet tbody th a")
                         if c.get_attribute("textContent") == HTML_DEV], 10)
    check(cell, "the rogue device's markup is its row's text (hidden by the filter \"rig\")")
    check(not d.find_elements(By.CSS_SELECTOR, "#fleet img"), "no element made of it")
    check(d.execute_script("return document.title") == "havtune — fleet", "no script of it ran")

    # --- a live update: rig-1 streams again; the cell follows the API within 1 s ---
    row = d.find_element(By.CSS_SELECTOR, 'tr[data-id="rig-1"]')
    before = d.find_element(By.CSS_SELECTOR, cell_css).text
    t0 = time.monotonic()
    stream = subprocess.Popen([a.havreplay, "--to-daemon", "--device-id", "rig-1", "--operator",
                               "alice", "--speed", "1", "--loop", a.recording],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(a.tmp, "stream.pid"), "w") as fp:
        fp.write(str(stream.pid))
    t_api = t_cell = None
    while time.monotonic() - t0 < 10 and t_cell is None:
        now = time.monotonic()
        if t_api is None:
            try:
                if "%.3f" % api_a8() != before:
                    t_api = now
            except Exception:
                pass
        if d.find_element(By.CSS_SELECTOR, cell_css).text != before:
            t_cell = time.monotonic()
        time.sleep(0.02)
    check(t_cell is not None, "the A(8) cell changes while rig-1 streams (was %s)" % before)
    lag = t_cell - (t_api if t_api is not None else t_cell)
    print("stream start -> API %.3f s, -> cell %.3f s" % ((t_api or t_cell) - t0, t_cell - t0))
    check(lag <= 1.0, "the cell follows the API's change within 1 s (%.3f s)" % lag)
    check(t_cell - t0 <= 4.0, "the cell changes within 4 s of the stream's start (%.2f s)" % (t_cell - t0))
    check(row.get_attribute("data-id") == "rig-1", "updated in place: the same row element")
    drain_console(d)

    # --- havweb killed: the banner; restarted: the page recovers by itself ---
    pid = int(open(os.path.join(a.tmp, "web.pid")).read())
    os.kill(pid, signal.SIGKILL)
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass  # the shell's child, not ours
    check(wait(lambda: d.find_element(By.ID, "banner").is_displayed(), 5),
          "the reconnecting banner shows after havweb is killed")
    d.save_screenshot(os.path.join(SHOTS, "fleet-reconnecting.png"))
    time.sleep(1.5)
    p = start_havweb()
    t_up = time.monotonic()
    check(wait(lambda: not d.find_element(By.ID, "banner").is_displayed(), 8),
          "the banner goes when havweb is back (%.2f s)" % (time.monotonic() - t_up))
    v1 = d.find_element(By.CSS_SELECTOR, cell_css).text
    check(wait(lambda: d.find_element(By.CSS_SELECTOR, cell_css).text != v1, 3),
          "the A(8) cell updates again after the restart")
    time.sleep(0.3)
    d.save_screenshot(os.path.join(SHOTS, "fleet.png"))
    drain_console(d)

    # --- 50 devices at 10 Hz: every row updated in place, the updates arriving ---
    feed = subprocess.Popen([a.fleetfeed, "devices", "50", "10", "12"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(a.tmp, "feed.pid"), "w") as fp:
        fp.write(str(feed.pid))
    check(wait(lambda: len(d.find_elements(By.CSS_SELECTOR, 'tr[data-id^="feed-"]')) == 50, 10),
          "the 50 devices' rows are on the fleet page")
    time.sleep(1)
    m = measure_fleet(d, 4)
    feed.kill()
    feed.wait()
    fed = [i for i in m["changed_ids"] if i.startswith("feed-")]
    print("50 devices at 10 Hz for 4 s: %d frames, p99 %.1f ms, %d long tasks, %d cells "
          "written, rows added %d, removed %d" % (m["n_frames"], m["p99"], len(m["longtasks"]),
                                                  m["cells"], m["rows_in"], m["rows_out"]))
    check(m["same"] == m["rows"] and m["rows_in"] == 0 and m["rows_out"] == 0,
          "no re-render: each of the %d rows the same element after 4 s of updates" % m["rows"])
    check(len(fed) == 50, "the updates arrive: all 50 devices' A(8) cells changed (%d)" % len(fed))
    check(m["cells"] >= 50 * 10 * 4 * 0.5,
          "about 10 updates a second per device reach the cells (%d cells written in 4 s)" % m["cells"])

    # --- the operators page: alice's day with her bars ---
    d.get(BASE + "/operators")
    arow = wait(lambda: d.find_element(By.CSS_SELECTOR, 'tr[data-id="alice"]'), 10)
    check(arow, "the operators page lists alice")
    bars = arow.find_elements(By.CSS_SELECTOR, '[role="progressbar"]')
    check(len(bars) == 2 and bars[0].get_attribute("aria-valuemax") == "2.5" and
          bars[1].get_attribute("aria-valuemax") == "5",
          "two progress bars against the EAV 2.5 and the ELV 5 m/s^2")
    cell = arow.find_element(By.CSS_SELECTOR, "td.c-a8").text
    check(bars[0].get_attribute("aria-valuenow") == cell and float(cell) > 2.5,
          "alice's A(8) %s over the EAV (drill-x's partial), the bar's aria-valuenow" % cell)
    check("drill-x" in arow.find_element(By.CSS_SELECTOR, "td.c-tools").text and
          "rig-1" in arow.find_element(By.CSS_SELECTOR, "td.c-tools").text,
          "her tools: drill-x and rig-1")
    d.save_screenshot(os.path.join(SHOTS, "operators.png"))
    drain_console(d)

    # --- the alerts page: the EAV alert of alice ---
    d.get(BASE + "/alerts")
    eav = wait(lambda: [r for r in d.find_elements(By.CSS_SELECTOR, "#alerts tbody tr")
                        if r.get_attribute("data-id").startswith("eav/alice/")], 10)
    check(eav, "the alerts page lists alice's EAV alert")
    check(eav[0].find_element(By.CSS_SELECTOR, "td.c-state").text == "raised",
          "its state: raised")
    html = wait(lambda: [r for r in d.find_elements(By.CSS_SELECTOR, "#alerts tbody tr")
                         if r.get_attribute("data-id").startswith("html/")], 5)
    check(html, "the rogue alert is listed")
    msg = html[0].find_element(By.CSS_SELECTOR, "td.c-message").get_attribute("textContent")
    check(msg == "<script>document.title='pwned'</script><b>bold</b>",
          "a rogue alert's markup is its text (%r)" % msg)
    check(not d.find_elements(By.CSS_SELECTOR, "#alerts b, #alerts script, #alerts u"),
          "no element made of it")
    title = d.execute_script("return document.title")
    check(title == "havtune — alerts", "no script of it ran (title %r)" % title)
    check(not d.find_elements(By.TAG_NAME, "button") or
          all("ack" not in b.text.lower() for b in d.find_elements(By.TAG_NAME, "button")),
          "no acknowledge button (read-only)")
    d.save_screenshot(os.path.join(SHOTS, "alerts.png"))
    drain_console(d)
    eav_id = eav[0].get_attribute("data-id")

    # --- a viewer: no button, and a forged POST from the page is refused by the server ---
    login(d, a.viewer)
    wait(lambda: d.find_elements(By.CSS_SELECTOR, '#alerts tbody tr'), 5)
    check(not d.find_elements(By.CSS_SELECTOR, "#alerts button.ack"), "a viewer has no button")
    check(not d.find_element(By.CSS_SELECTOR, "#alerts th.c-action").is_displayed(),
          "nor an Action column")
    st = d.execute_async_script(FORGE, eav_id)
    check(st == 403, "a viewer's forged fetch of /api/ack is 403 (%r)" % st)
    logout(d)
    drain_console(d)

    # --- a supervisor acknowledges alice's EAV alert with the keyboard ---
    login(d, a.sup)
    row_css = '#alerts tbody tr[data-id="%s"]' % eav_id
    b = wait(lambda: d.find_element(By.CSS_SELECTOR, row_css + " button.ack"), 10)
    check(b and b.text == "Acknowledge", "the EAV alert has an Acknowledge button")
    label = b.get_attribute("aria-label")
    check(label.startswith("Acknowledge ") and "alice" in label, "its label: %r" % label)
    d.save_screenshot(os.path.join(SHOTS, "alerts-supervisor.png"))
    b.send_keys(Keys.ENTER)
    state = wait(lambda: d.find_element(By.CSS_SELECTOR, row_css + " td.c-state").text
                 .startswith("acknowledged") and
                 d.find_element(By.CSS_SELECTOR, row_css + " td.c-state").text, 10)
    sup_name = a.sup.split(":")[0]
    check(state == "acknowledged by " + sup_name, "the row shows %r" % state)
    note = wait(lambda: "confirmed" in d.find_element(By.ID, "session").text and
                d.find_element(By.ID, "session").text, 5)
    check(note == "Acknowledged eav of alice: havfleet confirmed (by %s)." % sup_name,
          "the page says havfleet confirmed it: %r" % note)
    check(not d.find_elements(By.CSS_SELECTOR, row_css + " button.ack"),
          "no button on an acknowledged alert")
    d.save_screenshot(os.path.join(SHOTS, "alerts-acknowledged.png"))
    # no havfleet: havd still takes the command, nobody confirms it; the page says so
    os.kill(a.fleet_pid, signal.SIGKILL)
    hrow = '#alerts tbody tr[data-id^="eav/bob/"]'
    b = wait(lambda: d.find_element(By.CSS_SELECTOR, hrow + " button.ack"), 5)
    check(b, "bob's EAV alert has an Acknowledge button")
    t0 = time.monotonic()
    b.send_keys(Keys.ENTER)
    check(wait(lambda: "waiting for havfleet" in d.find_element(By.ID, "session").text, 2),
          "while it waits: " + d.find_element(By.ID, "session").text)
    note = wait(lambda: d.find_element(By.ID, "session").text.startswith("Not acknowledged") and
                d.find_element(By.ID, "session").text, 8)
    dt = time.monotonic() - t0
    check(note == "Not acknowledged: sent, but havfleet did not mark the alert acknowledged "
          "within 3 s (is havfleet running?).", "without havfleet: %r" % note)
    check(2.9 <= dt <= 6, "after the 3-s wait (%.1f s)" % dt)
    check(d.find_element(By.CSS_SELECTOR, hrow + " td.c-state").text == "raised" and
          b.is_enabled(), "the alert still raised, its button enabled again")
    d.save_screenshot(os.path.join(SHOTS, "alerts-ack-timeout.png"))
    logout(d)
    drain_console(d)

    # --- the device page: trends and bands drawn ---
    d.get(BASE + "/device?id=rig-1")
    check(wait(lambda: d.find_element(By.ID, "s-ahv").text.startswith("Latest"), 10),
          "the a_hv trend is drawn: " + d.find_element(By.ID, "s-ahv").text)
    check(wait(lambda: d.find_element(By.ID, "s-tuner").text.startswith("Latest"), 5),
          "the tuner trend is drawn: " + d.find_element(By.ID, "s-tuner").text)
    s_bands = d.find_element(By.ID, "s-bands").text
    print("bands:", s_bands)
    painted = d.execute_script(
        "const c = document.getElementById('c-ahv'), g = c.getContext('2d');"
        "const p = g.getImageData(0, 0, c.width, c.height).data; let n = 0;"
        "for (let i = 0; i < p.length; i += 4) if (p[i + 3] && (p[i] < 100 && p[i + 2] > 90)) n++;"
        "return n;")
    check(painted > 50, "the a_hv canvas has the trend's pixels (%d)" % painted)
    check(d.find_element(By.CSS_SELECTOR, ".f-a8").text.endswith("m/s²"), "the facts: A(8)")
    time.sleep(1.2)
    # the whole page in one picture: a window as tall as the page
    h = d.execute_script("return document.documentElement.scrollHeight")
    d.set_window_size(1280, min(int(h) + 120, 4000))
    time.sleep(0.5)
    d.save_screenshot(os.path.join(SHOTS, "device.png"))
    d.set_window_size(1280, 900)
    drain_console(d)

    # --- the history page: alice's days from the record store, by keyboard ---
    import sqlite3
    db = sqlite3.connect("file:%s?mode=ro" % a.db, uri=True)
    want = db.execute("SELECT day, a8, seal_seq FROM operator_day o WHERE operator_id = 'alice' "
                      "AND amendment = (SELECT max(amendment) FROM operator_day WHERE "
                      "day = o.day AND operator_id = o.operator_id) ORDER BY day DESC").fetchall()
    db.close()
    check(len(want) == 2 and want[1][2] is not None and want[0][2] is None,
          "the store has alice's two days, yesterday's sealed: %r" % (want,))
    d.get(BASE + "/history")
    op = d.find_element(By.ID, "operator")
    for i in ("operator", "from", "to"):
        check(d.find_element(By.CSS_SELECTOR, 'label[for="%s"]' % i).text, "the %s field has a label" % i)
    check(d.find_element(By.CSS_SELECTOR, 'nav a[aria-current="page"]').text == "History",
          "the nav marks the History page")
    op.send_keys("alice")
    op.send_keys(Keys.ENTER)
    rows = wait(lambda: len(d.find_elements(By.CSS_SELECTOR, "#history tbody tr")) == 2 and
                d.find_elements(By.CSS_SELECTOR, "#history tbody tr"), 10)
    check(rows, "Enter in the operator field shows alice's two days")
    check(d.current_url.endswith("/history?operator=alice"), "the query in the address: " + d.current_url)
    for tr, (day, a8, seq) in zip(rows, want):
        cell = tr.find_element(By.CSS_SELECTOR, "td.c-a8").text
        rec = tr.find_element(By.CSS_SELECTOR, "td.c-record").text
        check(tr.get_attribute("data-day") == day and cell == "%.3f" % a8,
              "%s: A(8) %s, the store's %.6f" % (day, cell, a8))
        check(rec == ("sealed (#%d)" % seq if seq else "live"), "%s: %s" % (day, rec))
    tools = rows[0].find_element(By.CSS_SELECTOR, "td.c-tools").text
    check("drill-x" in tools and "rig-1" in tools and "(RH 572E)" in tools,
          "today's tools, with their model: " + tools.replace("\n", "; "))
    csv_a = d.find_element(By.ID, "csv")
    check(csv_a.is_displayed() and csv_a.get_attribute("href").endswith("/api/history.csv?operator=alice"),
          "a CSV download of the same query")
    pdf_a = d.find_element(By.ID, "pdf")
    check(wait(lambda: pdf_a.is_displayed(), 3) and
          pdf_a.get_attribute("href").endswith("/api/history.pdf?operator=alice"),
          "a PDF report of the same query")
    d.save_screenshot(os.path.join(SHOTS, "history.png"))
    d.get(BASE + "/history?operator=nobody%20x")
    check(wait(lambda: d.find_element(By.ID, "status").text.startswith("No history: operator:"), 5),
          "a bad id: " + d.find_element(By.ID, "status").text)
    drain_console(d)

    # --- a phone: nothing wider than the screen but the tables' own scrolling ---
    d.set_window_size(390, 844)
    d.get(BASE + "/")
    wait(lambda: d.find_element(By.CSS_SELECTOR, cell_css).text not in ("", "–"), 5)
    sw, iw = d.execute_script(
        "return [document.documentElement.scrollWidth, window.innerWidth]")
    check(sw <= iw + 1, "the fleet page fits a phone's width (%d <= %d)" % (sw, iw))
    check(d.find_element(By.CSS_SELECTOR, 'meta[name="viewport"]'), "a viewport meta")
    d.save_screenshot(os.path.join(SHOTS, "fleet-phone.png"))
    d.get(BASE + "/history?operator=alice")
    wait(lambda: len(d.find_elements(By.CSS_SELECTOR, "#history tbody tr")) == 2, 5)
    sw, iw = d.execute_script(
        "return [document.documentElement.scrollWidth, window.innerWidth]")
    check(sw <= iw + 1, "the history page fits a phone's width (%d <= %d)" % (sw, iw))
    d.save_screenshot(os.path.join(SHOTS, "history-phone.png"))
    drain_console(d)

    # --- [http] read = logged_in: the pages go to the login, the data comes after it, and an
    # open page whose session ends goes back to the login by itself ---
    import re
    conf2 = os.path.join(a.tmp, "web-ro.conf")
    with open(a.config) as f, open(conf2, "w") as g:
        g.write(f.read() + "[http]\nread = logged_in\n")
    log2 = os.path.join(a.tmp, "web-ro.log")
    web2 = subprocess.Popen([a.havweb, "--config", conf2, "--listen", "127.0.0.1:0",
                             "--duration", "60"], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=open(log2, "w"))
    try:
        check(wait(lambda: "read by logged-in users only" in open(log2).read(), 5),
              "a havweb with read = logged_in: " + open(log2).read().strip())
        port2 = int(re.search(r"serving http://127\.0\.0\.1:(\d+)/", open(log2).read()).group(1))
        B2 = "http://127.0.0.1:%d" % port2
        d.get(B2 + "/")
        check(wait(lambda: d.current_url == B2 + "/login", 5),
              "the fleet page of an anonymous browser goes to the login (%s)" % d.current_url)
        check(wait(lambda: d.find_element(By.ID, "who-reads").text.startswith("Log in to read"), 5),
              "the login page says why: " + d.find_element(By.ID, "who-reads").text)
        name, pw = a.viewer.split(":", 1)
        d.find_element(By.ID, "user").send_keys(name)
        d.find_element(By.ID, "password").send_keys(pw)
        d.find_element(By.ID, "submit").click()
        check(wait(lambda: d.current_url == B2 + "/alerts", 10), "logged in: the alerts page")
        check(wait(lambda: ("as " + name) in d.find_element(By.ID, "session").text, 5),
              "the alerts page says who: " + d.find_element(By.ID, "session").text)
        d.get(B2 + "/")
        txt = wait(lambda: d.find_element(By.CSS_SELECTOR, cell_css).text not in ("", "–") and
                   d.find_element(By.CSS_SELECTOR, cell_css).text, 10)
        check(txt, "and the fleet page: rig-1's A(8) %r" % txt)
        # the session ends under the open page (a logout from the page's console): its event
        # stream ends, and the page goes to the login
        st = d.execute_async_script("""
const done = arguments[arguments.length - 1];
fetch('/api/session').then((r) => r.json()).then((s) => fetch('/logout', {method: 'POST',
    headers: {'X-CSRF-Token': s.csrf || ''}})).then((r) => done(r.status), (e) => done(String(e)));
""")
        check(st == 200, "logged out under the open fleet page (%r)" % st)
        t0 = time.monotonic()
        check(wait(lambda: d.current_url == B2 + "/login", 8),
              "the open page went to the login by itself (%.1f s)" % (time.monotonic() - t0))
        d.save_screenshot(os.path.join(SHOTS, "login-to-read.png"))
        d.get(B2 + "/operators")
        check(wait(lambda: d.current_url == B2 + "/login", 5), "the operators page too")
    finally:
        web2.terminate()
        web2.wait()
    # its 401s and the stream it ended are expected
    drain_console(d)
    console[:] = [e for e in console if ":%d/" % port2 not in e["message"]]

    # --- no CSP violation, no script error (refused connections while havweb was down are
    # the kill's, expected) ---
    # (nor the viewer's forged ack, refused on purpose)
    bad = [e for e in console if e["level"] == "SEVERE" and "ERR_CONNECTION_REFUSED" not in
           e["message"] and "api/events" not in e["message"] and
           not ("api/ack" in e["message"] and ("403" in e["message"] or "504" in e["message"])) and
           not ("api/history" in e["message"] and "400" in e["message"])]
    for e in console:
        print("console:", e["level"], e["message"][:200])
    check(not bad, "no CSP violation or script error in the console")
finally:
    if stream:
        stream.kill()
        stream.wait()
    d.quit()

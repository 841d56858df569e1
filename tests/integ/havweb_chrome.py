# SPDX-License-Identifier: MIT
# Shared by tests/integ/havweb_browser.py and bench/bench_web.sh: headless chromium through
# chromedriver, allowed to reach 127.0.0.1 only, and a measurement of the fleet page made in
# the page itself (frame intervals, long tasks, how its rows change).
import os

from selenium import webdriver
from selenium.webdriver.chrome.service import Service


def chrome(tmp, size="1280,900"):
    """A headless chromium whose profile and driver log are in tmp."""
    o = webdriver.ChromeOptions()
    o.binary_location = "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--user-data-dir=" + os.path.join(tmp, "chrome"), "--window-size=" + size,
                # nothing but 127.0.0.1: no name resolves, every other request to a closed port
                "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE 127.0.0.1",
                "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=127.0.0.1",
                "--no-first-run", "--no-default-browser-check", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--disable-extensions",
                "--disable-default-apps", "--metrics-recording-only", "--no-pings"):
        o.add_argument(arg)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    svc = Service(executable_path="/usr/bin/chromedriver",
                  log_path=os.path.join(tmp, "chromedriver.log"))
    d = webdriver.Chrome(service=svc, options=o)
    d.set_page_load_timeout(10)
    d.set_script_timeout(60)
    return d


# For arguments[0] s on the fleet page: every requestAnimationFrame interval (ms), the long
# tasks (PerformanceObserver 'longtask', > 50 ms), the row elements added to or removed from
# the table (a full re-render replaces them all), the cells whose text was written, and per
# row whether it is the same element at the end as at the start and whether its A(8) changed.
FLEET_JS = """
const secs = arguments[0], done = arguments[arguments.length - 1];
const tbody = document.querySelector('#fleet tbody');
const start = new Map([...tbody.rows].map((tr) => [tr.dataset.id,
    { tr, a8: tr.querySelector('td.c-a8').textContent }]));
const frames = [], lt = [];
let rowsIn = 0, rowsOut = 0, cells = 0, last = null, stop = false;
const mo = new MutationObserver((ms) => {
    for (const m of ms) {
        if (m.target === tbody) {
            m.addedNodes.forEach((n) => { if (n.nodeName === 'TR') rowsIn++; });
            m.removedNodes.forEach((n) => { if (n.nodeName === 'TR') rowsOut++; });
        } else {
            cells++;
        }
    }
});
mo.observe(tbody, { childList: true, subtree: true, characterData: true });
let po = null;
try {
    po = new PerformanceObserver((l) => l.getEntries().forEach((e) => lt.push(e.duration)));
    po.observe({ type: 'longtask' });
} catch (e) { /* no longtask support: none counted */ }
function frame(t) {
    if (last !== null)
        frames.push(t - last);
    last = t;
    if (!stop)
        requestAnimationFrame(frame);
}
requestAnimationFrame(frame);
setTimeout(() => {
    stop = true;
    mo.disconnect();
    if (po)
        po.disconnect();
    let same = 0, changed = 0;
    const changed_ids = [];
    for (const [id, s] of start) {
        const tr = tbody.querySelector('tr[data-id="' + CSS.escape(id) + '"]');
        if (tr === s.tr)
            same++;
        if (tr && tr.querySelector('td.c-a8').textContent !== s.a8)
            changed_ids.push(id);
    }
    done({ frames, longtasks: lt, rows_in: rowsIn, rows_out: rowsOut, cells,
           rows: start.size, same, changed: changed_ids.length, changed_ids, secs });
}, secs * 1000);
"""


def pct(v, p):
    """The p-th percentile (0..100) of v, nearest rank."""
    s = sorted(v)
    return s[min(len(s) - 1, max(0, int(round(p / 100.0 * (len(s) - 1)))))] if s else float("nan")


def measure_fleet(d, seconds):
    """FLEET_JS for seconds, with the frame interval's p50/p99/max (ms) added."""
    m = d.execute_async_script(FLEET_JS, seconds)
    f = m["frames"]
    m.update(n_frames=len(f), p50=pct(f, 50), p99=pct(f, 99), max=max(f) if f else float("nan"))
    return m

"""The HTML report: self-contained pages that a browser shows without a missing image or a console error.

``browser_check`` drives Debian's headless Chromium over the DevTools protocol (tornado's websocket
client, a dependency of dask.distributed): it loads a page, collects console errors, uncaught
exceptions and failed loads, and counts the images that did not decode. The set-up installs
``chromium`` with apt-get if it is missing (CI runs only ``make test``).
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest

from studies import report
from studies.figures import line_plot
from studies.page import Figure, Page, Section, Table, quantities
from studies.spec import Study

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="session")
def chromium() -> str:
    path = shutil.which("chromium")
    if path is None:
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        got = subprocess.run(["apt-get", "install", "-y", "chromium"], capture_output=True, text=True, env=env)
        if got.returncode != 0:
            subprocess.run(["apt-get", "update"], capture_output=True, env=env)
            got = subprocess.run(["apt-get", "install", "-y", "chromium"], capture_output=True, text=True, env=env)
        path = shutil.which("chromium")
        assert path, f"could not install chromium: {got.stderr[-2000:]}"
    return path


def browser_check(chromium: str, page: Path, profile: Path) -> dict:
    """Load ``page`` in headless Chromium; return images, broken images, console errors."""
    proc = subprocess.Popen([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "--remote-debugging-port=0",
                             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.exists() and len(port_file.read_text().split()) >= 2):
            assert proc.poll() is None and time.monotonic() < deadline, "chromium did not start"
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        return asyncio.run(_inspect(port, page.resolve().as_uri()))
    finally:
        proc.kill()
        proc.wait()


async def _inspect(port: int, url: str) -> dict:
    from tornado.httpclient import AsyncHTTPClient
    from tornado.websocket import websocket_connect

    targets = json.loads((await AsyncHTTPClient().fetch(f"http://127.0.0.1:{port}/json/list")).body)
    ws = await websocket_connect(next(t for t in targets if t["type"] == "page")["webSocketDebuggerUrl"])
    errors, ids = [], iter(range(1, 10**6))

    async def call(method, **params):
        i = next(ids)
        ws.write_message(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            msg = json.loads(await asyncio.wait_for(ws.read_message(), 60))
            if msg.get("id") == i:
                return msg.get("result", {})
            _collect(msg, errors)

    for domain in ("Runtime", "Log", "Page"):
        await call(f"{domain}.enable")
    await call("Page.navigate", url=url)
    while True:
        msg = json.loads(await asyncio.wait_for(ws.read_message(), 60))
        if msg.get("method") == "Page.loadEventFired":
            break
        _collect(msg, errors)
    got = await call("Runtime.evaluate", returnByValue=True, expression=(
        "JSON.stringify(Array.from(document.images).map(i => i.complete && i.naturalWidth > 0))"))
    ws.close()
    images = json.loads(got["result"]["value"])
    return {"images": len(images), "broken": images.count(False), "errors": errors}


def _collect(msg: dict, errors: list) -> None:
    p = msg.get("params", {})
    if msg.get("method") == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
        errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
    elif msg.get("method") == "Runtime.exceptionThrown":
        errors.append(p.get("exceptionDetails", {}).get("text", "exception"))
    elif msg.get("method") == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
        errors.append(p["entry"].get("text", ""))


def external_links(html: str) -> list[str]:
    """src / href values that leave the report folder (anything but data:, #anchors and relative paths)."""
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)["']""", html)
    return [r for r in refs if re.match(r"^[a-z][a-z0-9+.-]*:", r, re.I) and not r.startswith("data:")]


def _study(tmp_path) -> Study:
    return Study("demo", "Demo", "A page with a figure.\n\nSecond paragraph.", "coarsening", 1.0, {}, (), (),
                 "full", str(tmp_path / "demo.toml"), {})


def _page() -> Page:
    data = pd.DataFrame({"t": [1, 10, 100], "Omega": [100.0, 46.0, 21.5]})
    png = line_plot([{"label": "run", "x": data.t, "y": data.Omega}], xlabel="t", ylabel="Omega", logx=True, logy=True)
    return Page((Section("Results", "Omega falls.", figures=(Figure("Omega(t)", png, data, "a caption"),),
                         tables=(Table("Numbers", data),)),),
                quantities([{"quantity": "exponent", "value": -1 / 3, "method": "x"}]))


def _runs() -> pd.DataFrame:
    return pd.DataFrame([{"group": "g", "method": "spectral", "status": "ok", "status_text": "ok",
                          "pending": False, "wall_time_s": 1.5, "steps": 10, "key": "ab" * 32},
                         {"group": "g", "method": "sph", "status": "diverged", "pending": False,
                          "status_text": "diverged at t = 12: c left (0, 1)", "wall_time_s": 0.5, "steps": 3,
                          "key": "cd" * 32}])


def test_a_page_is_self_contained_and_says_where_it_came_from(tmp_path):
    gates = [{"name": "g", "quantity": "exponent", "where": {"method": "x"}, "op": "within", "bound": -1 / 3,
              "tol": 0.05, "value": -0.3, "margin": 0.05 - abs(-0.3 + 1 / 3), "status": "pass", "note": "",
              "basis": "theory -1/3; measured -0.300 +- 0.028 at abc1234"}]
    meta = report.write_study(tmp_path, _study(tmp_path), _page(), gates, _runs(), digest="d")
    html = (tmp_path / "demo.html").read_text()
    assert external_links(html) == []
    assert html.count("data:image/png;base64,") == 1
    for expected in ("git ", "solver source", "machine", "numpy", "within -0.333333 ± 0.05", "0.01667",
                     "diverged at t = 12: c left (0, 1)", "46", "measured -0.300 +- 0.028 at abc1234"):
        assert expected in html, expected
    assert meta["counts"] == {"ok": 1, "diverged": 1} and meta["gate_counts"] == {"pass": 1}
    assert math.isclose(meta["wall_s"], 2.0) and meta["cost_s"] == 0.0  # no cpu_time_s column: nothing measured
    index = report.write_index(tmp_path).read_text()
    assert 'href="demo.html"' in index and external_links(index) == []
    assert pd.read_parquet(tmp_path / "demo" / "results.parquet").shape == (2, 8)


def test_invariant_gates_are_shown_apart_and_not_counted_as_evidence(tmp_path):
    base = {"quantity": "mass_drift", "where": {}, "op": "<=", "bound": 1e-9, "tol": None, "note": ""}
    gates = [dict(base, name="accurate", kind="accuracy", value=1e-12, margin=1e-9, status="pass"),
             dict(base, name="by construction", kind="invariant", value=0.0, margin=1e-9, status="pass")]
    meta = report.write_study(tmp_path, _study(tmp_path), _page(), gates, _runs(), digest="d")
    html = (tmp_path / "demo.html").read_text()
    head, _, invariants = html.partition("Invariants enforced by construction")
    assert "accurate" in head and "by construction" not in head and "by construction" in invariants
    assert meta["gate_counts"] == {"pass": 1} and meta["invariant_counts"] == {"pass": 1}
    gates[1].update(status="fail", margin=-1.0)
    meta = report.write_study(tmp_path, _study(tmp_path), _page(), gates, _runs(), digest="d")
    assert meta["gate_counts"] == {"pass": 1, "invariant fail": 1} and meta["gate_class"] == "fail"


def test_chromium_shows_the_page_and_catches_what_is_broken(tmp_path, chromium):
    report.write_study(tmp_path, _study(tmp_path), _page(), [], _runs(), digest="d")
    page = tmp_path / "demo.html"
    good = browser_check(chromium, page, tmp_path / "profile1")
    assert good == {"images": 1, "broken": 0, "errors": []}
    # the checker itself must be able to fail: a page with a broken image and a console error
    html = page.read_text().replace("</body>", "<img src='data:image/png;base64,AAAA'>"
                                              "<script>console.error('boom')</script></body>")
    (tmp_path / "broken.html").write_text(html)
    bad = browser_check(chromium, tmp_path / "broken.html", tmp_path / "profile2")
    assert bad["images"] == 2 and bad["broken"] == 1 and any("boom" in e for e in bad["errors"])

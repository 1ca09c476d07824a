"""``report.html`` opens from disk in a real browser: every picture and the video load, nothing errs,
nothing is fetched from elsewhere.

The browser is headless Chromium driven over its DevTools protocol on a pipe
(``--remote-debugging-pipe``: no port, no websocket library). The checks run through the protocol
after the page has loaded, so the page under test is the report exactly as written.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from coopt_core.report_html import REPORT, run_commands, verdict, write_run_report

CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"),
                             shutil.which("google-chrome")) if p), None)

MEDIA_CHECK = """(async () => {
  const images = [...document.images].map(i => ({name: i.alt, ok: i.complete && i.naturalWidth > 0}));
  const videos = await Promise.all([...document.querySelectorAll('video')].map(v => new Promise(done => {
    const report = () => done({ok: v.readyState >= 2 && !v.error && v.videoWidth > 0 && v.duration > 0,
                               state: v.readyState, error: v.error && v.error.code});
    if (v.readyState >= 2 || v.error) { report(); return; }
    v.addEventListener('loadeddata', report, {once: true});
    v.addEventListener('error', report, {once: true});
    setTimeout(report, 8000);
  })));
  await new Promise(done => setTimeout(done, 500));  // the video's loading spinner gone from the screenshot
  return {images, videos, text: document.body.innerText, scripts: document.scripts.length,
          height: document.documentElement.scrollHeight};
})()"""


class Browser:
    """Headless Chromium over the DevTools protocol on fds 3 and 4 (NUL-separated JSON messages).

    Args:
        profile: A private user-data directory.
        timeout: Seconds any one answer may take.
    """

    def __init__(self, profile: Path, timeout: float = 20.0) -> None:
        self.timeout = timeout
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def child_fds() -> None:  # the protocol's fds 3 (commands) and 4 (answers) in the child
            # first above 4, so that neither end already is 3 or 4 (dup2 onto itself keeps close-on-exec)
            a, b = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD, 10), fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)

        args = [str(CHROMIUM), "--headless", "--remote-debugging-pipe", f"--user-data-dir={profile}",
                "--no-first-run", "--no-default-browser-check", "--disable-gpu", "--mute-audio",
                "--disable-extensions", "--disable-background-networking", "about:blank"]
        if os.geteuid() == 0:
            args.insert(1, "--no-sandbox")
        self._log = open(profile.parent / "chromium.log", "wb")  # noqa: SIM115 - closed in close()
        self.proc = subprocess.Popen(args, preexec_fn=child_fds, close_fds=False, stdin=subprocess.DEVNULL,
                                     stdout=self._log, stderr=self._log)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buffer = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def send(self, method: str, params: dict[str, Any] | None = None, session: str | None = None) -> dict[str, Any]:
        """Send one command and wait for its answer (events that arrive meanwhile are kept)."""
        self._id += 1
        message: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        answer = self.wait(lambda m: m.get("id") == self._id)
        assert "error" not in answer, (method, answer)
        return answer.get("result", {})

    def wait(self, match: Callable[[dict[str, Any]], bool], timeout: float | None = None) -> dict[str, Any]:
        """The next message that ``match``es."""
        deadline = time.monotonic() + (timeout or self.timeout)
        while True:
            while b"\0" not in self._buffer:
                left = deadline - time.monotonic()
                ready, _, _ = select.select([self._from_chrome], [], [], max(0.0, left))
                if not ready:
                    raise TimeoutError("chromium did not answer in time")
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise EOFError("chromium exited")
                self._buffer += chunk
            raw, self._buffer = self._buffer.split(b"\0", 1)
            message = json.loads(raw)
            if match(message):
                return message
            self.events.append(message)

    def open(self, path: Path, screenshot: Path) -> dict[str, Any]:
        """Load ``path`` in a new tab; return the media check, console errors, requests; save a screenshot."""
        self.events.clear()
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable", session=session)
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": False}, session=session)
        self.send("Page.navigate", {"url": path.resolve().as_uri()}, session=session)
        self.wait(lambda m: m.get("method") == "Page.loadEventFired" and m.get("sessionId") == session)
        check = self.send("Runtime.evaluate", {"expression": MEDIA_CHECK, "awaitPromise": True,
                                               "returnByValue": True}, session=session)["result"]["value"]
        shot = self.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True}, session=session)
        screenshot.write_bytes(base64.b64decode(shot["data"]))
        self.send("Target.closeTarget", {"targetId": target})
        mine = [e for e in self.events if e.get("sessionId") == session]
        check["errors"] = [e["params"] for e in mine if (
            e.get("method") == "Runtime.exceptionThrown"
            or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] in ("error", "assert"))
            or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error"))]
        check["requests"] = [e["params"]["request"]["url"] for e in mine
                             if e.get("method") == "Network.requestWillBeSent"]
        return check

    def close(self) -> None:
        """End the browser (politely, then for sure)."""
        try:
            self.send("Browser.close")
        except (OSError, TimeoutError, EOFError):
            pass
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        for fd in (self._to_chrome, self._from_chrome):
            os.close(fd)
        self._log.close()


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Browser]:
    if CHROMIUM is None:
        pytest.skip("no chromium on PATH: the reports are not checked in a browser (scripts/setup.sh installs "
                    "Debian's chromium where apt is available)")
    root = tmp_path_factory.mktemp("chromium")
    b = Browser(root / "profile")
    try:
        version = b.send("Browser.getVersion")["product"]
    except (OSError, TimeoutError, EOFError) as exc:  # a browser that cannot start here says nothing of the pages
        b.close()
        log = (root / "chromium.log").read_text(errors="replace").strip().splitlines()[-3:]
        pytest.skip(f"{CHROMIUM} does not start ({type(exc).__name__}: {exc}): {' | '.join(log)}")
    assert version.startswith(("Chrome/", "HeadlessChrome/")), version
    yield b
    b.close()


def assert_loads(browser: Browser, page: Path, screenshot: Path, images: int, videos: int) -> dict[str, Any]:
    """The page loads with no console error, fetches nothing but itself, and every picture and video plays."""
    check = browser.open(page, screenshot)
    assert check["errors"] == [], check["errors"]
    assert all(u == page.resolve().as_uri() or u.startswith("data:") for u in check["requests"]), check["requests"]
    assert check["scripts"] == 0
    assert [i for i in check["images"] if not i["ok"]] == [] and len(check["images"]) == images, check["images"]
    assert [v for v in check["videos"] if not v["ok"]] == [] and len(check["videos"]) == videos, check["videos"]
    assert screenshot.stat().st_size > 10_000
    return check


# -- run directories as coopt writes them -------------------------------------------------------
def make_run(run: Path, seed: int = 0, finished: bool = True, media: bool = True, score: float = 12.5) -> Path:
    """A run directory with the files a run writes, plots drawn and a video encoded by coopt's own code."""
    from matplotlib.image import imsave

    from coopt_core.plots import plot_metrics, plot_sampled_returns
    from coopt_core.video import write_mp4

    run.mkdir(parents=True)
    (run / "config.yaml").write_text(
        f"seed: {seed}\nbudget:\n  name: smoke\nspace:\n  name: toy\n  note: <b>not markup</b>\nsim:\n  name: toysim\n"
        "algorithm:\n  name: coopt\n  total_steps: 300\n")
    command = f"coopt run +space=toy +sim=toysim seed={seed}"
    lines = [f"[coopt] {command} (2026-12-25 03:00:00)"]
    with open(run / "metrics.jsonl", "w") as fh:
        for i in range(3):
            fh.write(json.dumps({"iteration": i + 1, "progress": 100 * (i + 1), "return_mean": float(i + seed),
                                 "loss": 1.0 / (i + 1), "sampled_returns": [float(i), float(i) + 0.5]}) + "\n")
    plot_metrics(run, "env steps")
    plot_sampled_returns(run)
    if finished:
        design = {"length": 0.5, "mass": 1.25}
        (run / "summary.json").write_text(json.dumps({
            "space": "toy", "sim": "toysim", "algorithm": "coopt", "seed": seed, "budget": "smoke",
            "best_design": design, "best_score": score, "score_name": "return",
            "budget_used": {"unit": "env steps", "done": 300, "total": 300, "iterations": 3},
            "wall_time_s": 1.5, "exports": ["designs/best/robot.xml"],
            "versions": {"python": "3", "coopt-core": "0.1.0"}}))
        (run / "designs").mkdir()
        (run / "designs" / "top_k.json").write_text(json.dumps([{"design": design, "score": score}]))
        (run / "eval.json").write_text(json.dumps({"best_score": score, "episodes": 2}))
        lines.append("[coopt] run finished in 1.5 s")
    if media:
        best = run / "designs" / "best"
        best.mkdir(parents=True)
        ys, xs = np.mgrid[0:96, 0:128]
        imsave(best / "robot.png", np.stack([xs / 128, ys / 96, np.full_like(xs, 0.5, dtype=float)], -1))
        frames = []
        for k in range(12):  # a square moving right
            frame = np.full((48, 64, 3), 240, np.uint8)
            frame[16:32, 4 * k:4 * k + 16] = (30, 60, 200)
            frames.append(frame)
        write_mp4(frames, run / "designs" / "best.mp4", fps=12)
        for k in range(4):  # frames of a video: left out of the report
            imsave(best / f"frame_{k:03d}.png", np.zeros((4, 4, 3)))
    (run / "coopt.log").write_text("\n".join(lines) + "\n")
    return run


def test_run_report_embeds_plots_picture_and_video_that_load_in_a_browser(browser, tmp_path):
    run = make_run(tmp_path / "run")
    page = write_run_report(run)
    assert page == run / REPORT
    text = page.read_text()
    assert "coopt run +space=toy +sim=toysim seed=0" in text
    assert "&lt;b&gt;not markup&lt;/b&gt;" in text and "<b>not markup" not in text  # config escaped
    assert "http://" not in text and "https://" not in text and "<script" not in text and "<link" not in text
    assert "4 numbered frames" in text
    check = assert_loads(browser, page, tmp_path / "report.png", images=3, videos=1)  # 2 plots, robot.png
    assert "Finished: return 12.5 after 300 of 300 env steps in 1.5 s." in check["text"]
    assert {"metrics.png", "sampled_returns.png", "designs/best/robot.png"} <= {
        Path(i["name"]).name if i["name"].startswith("plots") else i["name"] for i in check["images"]}
    assert "eval.json" in check["text"] and "length" in check["text"]


def test_coopt_report_of_an_unfinished_run_without_pictures_says_what_is_absent(browser, tmp_path, capsys,
                                                                                 monkeypatch):
    from coopt_core import runner
    from coopt_core.cli import main
    from coopt_core.registry import Registry

    # an unfinished run's report builds no component: no plugin needs to load
    monkeypatch.setattr(runner, "get_registry", lambda: Registry(plugins=[], load_entry_points=False))
    run = make_run(tmp_path / "run", finished=False, media=False)
    (run / "plots" / "metrics.png").unlink()
    assert main(["report", str(run)]) == 0
    assert (run / "plots" / "metrics.png").exists()  # redrawn, as before
    assert str(run / REPORT) in capsys.readouterr().out
    check = assert_loads(browser, run / REPORT, tmp_path / "report.png", images=2, videos=0)
    assert "Unfinished (no checkpoint); continue it with: coopt resume" in check["text"]
    assert "No picture and no video of the design" in check["text"]
    assert "No summary.json" in check["text"] and "No versions" in check["text"]


def test_coopt_compare_writes_a_report_with_the_table_and_the_best_run(browser, tmp_path, capsys):
    from coopt_core.cli import main

    sweep = tmp_path / "sweep"
    make_run(sweep / "0", seed=0, score=3.0, media=False)
    make_run(sweep / "1", seed=1, score=7.0)
    write_run_report(sweep / "1")
    (sweep / "broken").mkdir()
    (sweep / "broken" / "summary.json").write_text("{")
    assert main(["compare", str(sweep)]) == 0
    assert str(sweep / REPORT) in capsys.readouterr().out
    text = (sweep / REPORT).read_text()
    assert 'href="1/report.html"' in text  # the run's own report, relative: it opens from disk too
    check = assert_loads(browser, sweep / REPORT, tmp_path / "compare.png", images=2, videos=1)
    assert "2 runs in 1 group; highest return: 7 (1)." in check["text"]
    assert "skipping run" in check["text"] and "broken" in check["text"]  # the damaged run is named
    assert "Best run: 1" in check["text"]


def test_a_run_whose_last_part_failed_says_so_and_names_each_command(tmp_path):
    run = make_run(tmp_path / "run", finished=False, media=False)
    with open(run / "coopt.log", "a") as fh:
        fh.write("[coopt] coopt resume runs/x (2026-12-25 03:10:00)\n/a/b.py:3: UserWarning: slow\n"
                 "coopt: error: The run setting seed=-1 is not valid.\n")
    assert verdict(run, None) == ("failed", "Failed (no checkpoint): The run setting seed=-1 is not valid. "
                                            "coopt.log holds 1 warning.")
    assert run_commands(run) == [("coopt run +space=toy +sim=toysim seed=0", "2026-12-25 03:00:00"),
                                 ("coopt resume runs/x", "2026-12-25 03:10:00")]
    (run / "coopt.log").unlink()  # an older run: the command from Hydra's record of the overrides
    (run / ".hydra").mkdir()
    (run / ".hydra" / "overrides.yaml").write_text("- +space=toy\n- seed=0\n")
    assert run_commands(run) == [("coopt run +space=toy seed=0", "")]
    assert verdict(run, None)[0] == "unfinished"

"""Benchmark: the view of the whole closed FCHEV run over WLTC 3b, in headless Chromium.

Runs the closed loop (SMC speed controller, the study's step and logging) over the whole
cycle, writes its view (`diagrams.view.write_view`), opens it in the system's Chromium
through Playwright and measures

* ``load_s``: from the navigation to the page ready (everything decoded and drawn);
* ``fps``: slider positions drawn per second, each set through the slider's input event
  and awaited to the next animation frame (60 of them, spread over the run);
* ``size_mb``: the file's size.

Targets (issue 22): load ≤ 2 s, ≥ 30 frames/s, file < 15 MB.  ``--png FILE`` also takes
the screenshot of the README (docs/view_fchev.png).

Usage::

    python benchmarks/view.py [--t-end 1800] [--controller smc|pid] [--png docs/view_fchev.png] [--keep FILE.html]

The last line printed is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from models.cycles import wltc_class3b
from models.fchev.control import closed_loop
from models.fchev.study import STEPS

#: the switches that keep a headless Chromium off the network and out of first-run work
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]


def chromium() -> str | None:
    """The system's Chromium, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


def measure(page, url: str, moves: int = 60) -> dict:
    """Load ``url`` in ``page`` and time the load and ``moves`` slider redraws."""
    t0 = time.perf_counter()
    page.goto(url)
    page.wait_for_function("window.emrView && window.emrView.ready", timeout=60000)
    load_s = time.perf_counter() - t0
    ready_ms = page.evaluate("window.emrView.readyMs")
    fps = page.evaluate("""async (moves) => {
        const slider = document.getElementById('emr-slider');
        const n = +slider.max;
        const frame = () => new Promise((ok) => requestAnimationFrame(() => ok()));
        await frame();
        const t0 = performance.now();
        for (let i = 0; i < moves; i++) {
            slider.value = String(Math.round((i * 0.61803 % 1) * n));
            slider.dispatchEvent(new Event('input'));
            await frame();
        }
        return moves / ((performance.now() - t0) / 1000);
    }""", moves)
    return {"load_s": load_s, "ready_ms": ready_ms, "fps": fps}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=1800.0)
    ap.add_argument("--controller", default="smc", choices=("smc", "pid"))
    ap.add_argument("--png", default=None, help="also write a screenshot of the view (the README's)")
    ap.add_argument("--keep", default=None, help="keep the HTML file there")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from diagrams.view import Run, write_view

    exe = chromium()
    if exe is None:
        raise SystemExit("no Chromium found: bash scripts/setup.sh --browser installs it")
    cycle = wltc_class3b().truncated(args.t_end)
    t0 = time.perf_counter()
    control, _ = closed_loop(args.controller, cycle)
    res = control.graph.compile(dt=STEPS.dt, method=STEPS.method).run(float(cycle.time_s[-1]), control.inputs,
                                                                     log_dt=STEPS.log_dt, progress=False)
    run_s = time.perf_counter() - t0
    folder = Path(tempfile.mkdtemp(prefix="emr-view-"))
    path = Path(args.keep) if args.keep else folder / "view.html"
    t1 = time.perf_counter()
    write_view([Run(res, args.controller)], path, title=f"FCHEV on {cycle.name}, {args.controller}")
    write_s = time.perf_counter() - t1
    size_mb = path.stat().st_size / 1e6
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1500, "height": 1000})
        figures = measure(page, path.resolve().as_uri())
        if args.png:
            # the README's picture: the extra-high-speed phase, the DC link's output plotted
            shot = browser.new_page(viewport={"width": 1800, "height": 1250})
            shot.goto(path.resolve().as_uri())
            shot.wait_for_function("window.emrView && window.emrView.ready", timeout=60000)
            shot.evaluate("window.emrView.setFrame(Math.round(0.83 * window.emrView.state.run.tFrame.length))")
            shot.evaluate("window.emrView.select({link: 'c_bus.out->drive.in'})")
            shot.screenshot(path=args.png)
        browser.close()
    if not args.keep:
        shutil.rmtree(folder, ignore_errors=True)
    out = {"rows": int(res.data.shape[0]), "columns": len(res.names), "run_s": run_s, "write_s": write_s,
           "size_mb": size_mb, **figures,
           "targets_met": bool(figures["load_s"] <= 2.0 and figures["fps"] >= 30.0 and size_mb < 15.0)}
    print(f"FCHEV {args.controller} over {cycle.name} ({args.t_end:g} s): {out['rows']} rows x {out['columns']} "
          f"columns; view {size_mb:.2f} MB written in {write_s:.1f} s; loads in {figures['load_s']:.2f} s "
          f"(ready at {figures['ready_ms']:.0f} ms); slider {figures['fps']:.0f} frames/s")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()

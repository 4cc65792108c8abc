"""Benchmark of a live demonstration: does the rig keep up with real time while a browser watches?

Runs ``demonstrate --live``'s session paced to the wall clock, with scripted key presses
(:mod:`pbd_drake.demonstration.keyscript`) in place of the person, and (unless
``--no-browser``) Debian's headless chromium showing the page throughout, as a person's
browser would; chromium's software rendering shares this machine's cores with the rig. Prints
the session's real-time factor (simulated time over the time spent simulating; ≥ 1 keeps up)
and its pacing (simulated over wall time), both measured in this run. ``--screenshot FILE``
saves the page (controls open) once the head is in its rebate, for docs/live-demonstration.md.

    python benchmarks/live_rig.py [--seed 1] [--strategy direct-head+direct-body] [--screenshot docs/live.png]
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

# the headless browser driver the tests use
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--strategy", default="direct-head+direct-body", help="HEAD+BODY (Table 5.1)")
    parser.add_argument("--no-browser", action="store_true", help="no page open (the rig alone)")
    parser.add_argument("--screenshot", type=Path, default=None, help="PNG of the page mid-demonstration")
    args = parser.parse_args()

    from pbd_drake.demonstration.keyscript import KeyScript
    from pbd_drake.demonstration.live import LiveSession
    from pbd_drake.replay import Replay
    from pbd_drake.task import load_task

    head, _, body = args.strategy.partition("+")
    task = load_task()
    with Replay() as page:
        session = LiveSession(task, page.meshcat, seed=args.seed, name="bench")
        script = KeyScript(session, head, body, seed=args.seed)
        browser = None
        if not args.no_browser:
            from browser import Browser, chromium

            if chromium() is None:
                print("no chromium: apt-get install chromium, or --no-browser", file=sys.stderr)
                return 2
            browser = Browser()
            browser.open(page.meshcat.web_url(), settle_s=4.0)
            # open the controls, and fold the scene tree so the status lines show
            browser.evaluate("document.querySelector('.dg .close-button').click();"
                             "Array.from(document.querySelectorAll('.dg li.title'))"
                             ".find(e => e.textContent.trim() === 'Scene').click()")
        shot = threading.Event()

        def step(s):
            script(s)
            if args.screenshot is not None and browser is not None and not shot.is_set() and script.phase >= 1:
                shot.set()
                threading.Thread(target=browser.screenshot, args=(args.screenshot,), daemon=True).start()

        start = time.perf_counter()
        outcome = session.run(pace=True, on_step=step, max_wall_s=300.0)
        wall = time.perf_counter() - start
        if browser is not None:
            browser.close()
    print(f"{args.strategy}, seed {args.seed}, {'no browser' if args.no_browser else 'headless chromium watching'}: "
          f"{outcome.ended}, {'goal' if outcome.reached_goal else 'not in the goal'}")
    print(f"  {outcome.rtf_line()}; {wall:.1f} s wall in all")
    if args.screenshot is not None and shot.is_set():
        print(f"  page saved to {args.screenshot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

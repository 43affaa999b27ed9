#!/usr/bin/python3
"""A scripted person relabels a recorded flight in the studio's page, in a real headless Chromium.

The person opens the page that `forestpilot studio` serves, plays a recorded flight at a third of
real time and steers with the arrow keys, following the simulated expert's labels of the frames
with a human reaction delay (bang-bang on the keys, as a person holding a spring-centred stick).
The script then checks the recording itself, with sqlite3:

  quick  (CTest, every build) about 10 s of flight:
         - the labels written (source "human", labeller "scripted") are the page's, frame by frame,
           and follow the key presses: a frame labelled after holding a key long enough carries
           its sign; they track the expert's labels;
         - frames skipped on the timeline stay unlabelled (no row, never 0);
         - the feedback line moves in screenshots: the cyan column is left of the centre while
           the left arrow is held, right of it while the right arrow is;
         - killing the server (SIGKILL) mid-session loses at most the last second of labels; a
           restarted server receives the rest from the page, and a reopened page continues after
           the last labelled frame;
         - a studio bound beyond loopback refuses the page without its token.
  full   (scripts/measure.sh, and the bench of docs/teaching.md) a 60 s flight; CTest runs it in
         Release on a 12 s flight (--flight-s 12 --eval-distance 60 --train-lambda 10):
         - the person's time to relabel it at 1/3 speed, loading included, is at most 3.2 min;
           the page draws at >= 30 fps at 640x360;
         - a policy trained on the browser's labels flies within noise of one trained on the
           same labels written directly into the recording (the person's command as the script
           saw each frame replaced by the next): the 95% intervals of their distance per failure
           overlap. Their imitation losses, and those of a policy trained on the expert's labels
           (which the person followed), are reported.

Usage: scripted_person.py --forestpilot BUILD/apps/forestpilot --work DIR [--mode quick|full]
       [--screenshots DIR] [--json FILE]
"""

import argparse
import ctypes
import json
import math
import os
import re
import shutil
import signal
import sqlite3
import statistics
import subprocess
import sys
import time
import urllib.error
import urllib.request

from PIL import Image
from selenium import webdriver
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.keys import Keys

REACTION_S = 0.25  # the person acts on what they saw this long ago
DEADBAND = 0.08  # no key while the command is this close to what the person wants
MIN_HOLD_S = 0.1  # a person presses or releases a key at most ten times a second
CYAN = (0x00, 0xE5, 0xFF)  # the feedback line (studio.css / studio.js)


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)
    print(f"ok: {message}", flush=True)


def run(cmd, **kw):
    print("$ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, **kw)


# ------------------------------------------------------------------------------ the recording


def frame_order_sql(source_param=True):
    return (
        "SELECT f.segment_id, f.frame_index, l.value FROM segments s "
        "CROSS JOIN frames f ON f.segment_id = s.segment_id "
        "LEFT JOIN labels l ON l.segment_id = f.segment_id AND l.frame_index = f.frame_index "
        "AND l.source = ? ORDER BY s.flight_id, s.segment_index, f.frame_index"
    )


def labels_of(db, source):
    """The label of `source` of every frame, in the page's order (None: no label)."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return [row[2] for row in con.execute(frame_order_sql(), (source,))]
    finally:
        con.close()


def labellers_of(db, source):
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return {r[0] for r in con.execute("SELECT DISTINCT labeller FROM labels WHERE source = ?", (source,))}
    finally:
        con.close()


def write_direct_labels(db, values):
    """Writes `values` (page order; None = skip) as labels of source "direct", bypassing the page."""
    con = sqlite3.connect(db)
    try:
        keys = [(r[0], r[1]) for r in con.execute(frame_order_sql(), ("direct",))]
        with con:
            for (segment, frame), v in zip(keys, values):
                if v is not None:
                    con.execute(
                        "INSERT OR REPLACE INTO labels (segment_id, frame_index, source, value, labeller) "
                        "VALUES (?, ?, 'direct', ?, 'script')",
                        (segment, frame, v),
                    )
    finally:
        con.close()


# ------------------------------------------------------------------------------ the studio


# every server this script started, so that main() stops those still running however the test ends
STARTED = []


def die_with_this_script():
    """In a started server, before it runs: the kernel kills it (SIGKILL) when this script dies, even
    when CTest's timeout kills the script, which then runs no cleanup of its own."""
    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class Studio:
    """`forestpilot studio RECORDING` (or `command`) in the background; its address read from the
    first line it prints."""

    def __init__(self, forestpilot, db, port=0, host="127.0.0.1", log=None, command=None):
        self.log = open(log, "ab") if log else subprocess.DEVNULL
        self.proc = subprocess.Popen(
            command or [forestpilot, "studio", db, "--port", str(port), "--host", host, "--labeller", "scripted"],
            stdout=subprocess.PIPE,
            stderr=self.log,
            preexec_fn=die_with_this_script,
        )
        STARTED.append(self)
        line = self.proc.stdout.readline().decode()
        m = re.search(r"(http://\S+)", line)
        if not m:
            self.proc.kill()
            raise Failure(f"the studio printed no address: {line!r}")
        self.url = m.group(1)
        self.port = int(re.search(r":(\d+)/", self.url).group(1))

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def browser(width=1400, height=900):
    o = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", f"--window-size={width},{height}"):
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=o)


def state(d):
    return d.execute_script("return window.studio.state()")


def wait_for(d, condition, timeout=30):
    start = time.time()
    while time.time() - start < timeout:
        v = d.execute_script("return " + condition)
        if v:
            return v
        time.sleep(0.05)
    raise Failure(f"timed out waiting for {condition}")


def console_errors(d):
    # network errors the test caused on purpose (the killed server) are not the page's
    return [
        e["message"]
        for e in d.get_log("browser")
        if e["level"] == "SEVERE" and "Failed to load resource" not in e["message"]
        and "net::ERR_CONNECTION_REFUSED" not in e["message"]
    ]


# ------------------------------------------------------------------------------ the person


class Person:
    """Holds the arrow keys to follow `targets` (the expert's labels), REACTION_S late."""

    def __init__(self, d, targets):
        self.d = d
        self.targets = targets
        self.history = []  # (time, target seen)
        self.key = None  # key held: Keys.ARROW_LEFT, Keys.ARROW_RIGHT or None
        self.held = []  # (key, since, until) of every hold, wall clock (ms, as Date.now())
        self.shown = None  # the frame the page showed at the last look
        self.replaced = {}  # frame -> the person's command when they saw it replaced by the next

    def press(self, key, now=False):
        """Holds `key` (None: nothing). A person changes keys at most every MIN_HOLD_S, unless `now`."""
        if key == self.key:
            return
        now_ms = time.time() * 1000
        if not now and self.held and now_ms - max(self.held[-1][1], self.held[-1][2] or 0) < MIN_HOLD_S * 1000:
            return
        chain = ActionChains(self.d)
        if self.key is not None:
            chain.key_up(self.key)
            self.held[-1][2] = now_ms
        if key is not None:
            chain.key_down(key)
            self.held.append([key, now_ms, None])
        chain.perform()
        self.key = key

    def step(self, s):
        """One look at the page and a decision: what the person does every ~30 ms."""
        if self.shown is not None and s["index"] == self.shown + 1:
            # the frame shown gave way to the next: the command the person gave then, as seen
            self.replaced[self.shown] = s["command"]
        self.shown = s["index"]
        now = time.monotonic()
        target = self.targets[s["index"]] or 0.0
        self.history.append((now, target))
        seen = [t for (at, t) in self.history if at <= now - REACTION_S]
        wanted = seen[-1] if seen else 0.0
        command = s["command"]
        if wanted > command + DEADBAND:
            self.press(Keys.ARROW_LEFT)
        elif wanted < command - DEADBAND:
            self.press(Keys.ARROW_RIGHT)
        else:
            self.press(None)

    def release(self):
        self.press(None, now=True)


def feedback_line_x(png_path):
    """Column of the cyan feedback line in a screenshot of the canvas, as a fraction of its width."""
    img = Image.open(png_path).convert("RGB")
    w, h = img.size
    px = img.load()
    counts = []
    for x in range(w):
        n = 0
        for y in range(0, h, 4):
            r, g, b = px[x, y]
            if abs(r - CYAN[0]) < 60 and abs(g - CYAN[1]) < 60 and abs(b - CYAN[2]) < 60:
                n += 1
        counts.append(n)
    best = max(range(w), key=lambda x: counts[x])
    if counts[best] < (h // 4) * 0.5:
        raise Failure(f"{png_path}: no feedback line (cyan column) found")
    return best / (w - 1)


def canvas_shot(d, path):
    d.find_element("id", "relabel-canvas").screenshot(path)
    return path


def play_and_follow(d, person, until_index=None, on_step=None, timeout=600):
    """Plays from where the page is and follows the targets until the end (or until_index)."""
    ActionChains(d).send_keys(" ").perform()
    wait_for(d, "window.studio.state().playing", 5)
    fps = []
    start = time.time()
    last_fps = 0.0
    while True:
        s = state(d)
        if not s["playing"] or (until_index is not None and s["index"] >= until_index):
            break
        if time.time() - start > timeout:
            raise Failure("playback did not end")
        person.step(s)
        if on_step:
            on_step(s)
        if time.time() - last_fps > 1.0:
            fps.append(d.execute_script("return window.studio.fps()"))
            last_fps = time.time()
        time.sleep(0.01)
    person.release()
    if until_index is not None and state(d)["playing"]:
        ActionChains(d).send_keys(" ").perform()  # pause
    return fps


def label_log(d):
    return d.execute_script("return window.studio.labelLog")


def last_values(log):
    out = {}
    for e in log:
        out[e["i"]] = e["value"]
    return out


RAMP_PER_S = 2.5  # the page's arrow-key ramp (studio.js)
RETURN_PER_S = 3.0  # and its spring back to 0


def key_log(d):
    """The arrow key changes the page received: {key: ArrowLeft|ArrowRight|all, down, at}."""
    return d.execute_script("return window.studio.keyLog")


def keys_command(keys, at_ms):
    """The command the keys give at `at_ms` (the page's ramp), from the page's log of the key
    changes it received."""
    command, t, left, right = 0.0, None, False, False
    for e in keys + [{"key": None, "down": False, "at": at_ms}]:
        when = min(e["at"], at_ms)
        if t is not None:
            dt = (when - t) / 1000.0
            target = 0.0 if left == right else (1.0 if left else -1.0)
            rate = RETURN_PER_S if target == 0.0 else RAMP_PER_S
            gap = target - command
            command = target if abs(gap) <= rate * dt else command + math.copysign(rate * dt, gap)
        t = when
        if e["at"] >= at_ms:
            break
        if e["key"] in ("ArrowLeft", "all"):
            left = e["down"] and e["key"] == "ArrowLeft"
        if e["key"] in ("ArrowRight", "all"):
            right = e["down"] and e["key"] == "ArrowRight"
    return command


KEY_SLACK_MS = 150  # the page applies a key over the time since its last drawn frame: under this


def check_labels_follow_keys(log, keys):
    """How far each label is from the command the keys the page received gave (its ramp) at some
    moment within KEY_SLACK_MS of the label's time. Returns the errors, ascending."""
    errors = []
    for e in log:
        errors.append(min(abs(e["value"] - keys_command(keys, e["at"] + dt))
                          for dt in range(-KEY_SLACK_MS, KEY_SLACK_MS + 1, 10)))
    return sorted(errors)


def check_keys_arrived(keys, holds):
    """Every key the script pressed reached the page, in order. Returns the delivery lags (ms)."""
    downs = [e for e in keys if e["down"]]
    pressed = ["ArrowLeft" if key == Keys.ARROW_LEFT else "ArrowRight" for key, _, _ in holds]
    check([e["key"] for e in downs] == pressed,
          f"the page received the {len(pressed)} key presses in order ({len(downs)} arrived)")
    return sorted(e["at"] - since for e, (_, since, _) in zip(downs, holds))


def correlation(a, b):
    ma, mb = statistics.fmean(a), statistics.fmean(b)
    va = sum((x - ma) ** 2 for x in a)
    vb = sum((y - mb) ** 2 for y in b)
    if va == 0 or vb == 0:
        return 0.0
    return sum((x - ma) * (y - mb) for x, y in zip(a, b)) / math.sqrt(va * vb)


# ------------------------------------------------------------------------------ quick


def quick(args):
    db = os.path.join(args.work, "flight.db")
    # 12 s of the expert flying the park with its camera frames kept: what a person relabels
    run([args.forestpilot, "fly", "--world", "park", "--pilot", "expert", "--distance", "12",
         "--frames", "jpeg", "--out", db], stdout=subprocess.DEVNULL)
    expert = labels_of(db, "expert")
    n = len(expert)
    check(n >= 100, f"the recording has {n} frames, each with an expert label")

    studio = Studio(args.forestpilot, db, log=os.path.join(args.work, "studio.log"))
    d = browser()
    try:
        d.get(studio.url + "#relabel")
        wait_for(d, "window.studio && window.studio.ready")
        s = state(d)
        check(s["view"] == "relabel" and s["frames"] == n and s["slowdown"] == 3,
              f"the page shows frame 1 of {n} at a third of real time")
        if args.screenshots:
            d.save_screenshot(os.path.join(args.screenshots, "relabel-start.png"))

        # the feedback line follows the keys: hold left, then right, while paused
        # (held well beyond the ramp's 0.4 s and 0.8 s: a busy machine draws fewer frames)
        ActionChains(d).key_down(Keys.ARROW_LEFT).perform()
        time.sleep(1.0)
        left = feedback_line_x(canvas_shot(d, os.path.join(args.work, "line-left.png")))
        ActionChains(d).key_up(Keys.ARROW_LEFT).key_down(Keys.ARROW_RIGHT).perform()
        time.sleep(1.5)
        right = feedback_line_x(canvas_shot(d, os.path.join(args.work, "line-right.png")))
        ActionChains(d).key_up(Keys.ARROW_RIGHT).perform()
        time.sleep(1.0)
        centre = feedback_line_x(canvas_shot(d, os.path.join(args.work, "line-centre.png")))
        check(left < 0.2 and right > 0.8 and abs(centre - 0.5) < 0.05,
              f"the feedback line moves in screenshots: left key {left:.2f}, right key {right:.2f}, "
              f"released {centre:.2f} of the width")
        check(state(d)["labelled"] == 0, "steering while paused labels nothing")

        # play a third of the flight following the expert
        keys_before = len(key_log(d))
        person = Person(d, expert)
        third = n // 3
        play_and_follow(d, person, until_index=third)
        # skip 20 frames on the timeline (scrubbing labels nothing), then go on
        skip_from = state(d)["index"]
        d.execute_script(
            "const t = document.getElementById('timeline'); t.value = String(arguments[0]);"
            "t.dispatchEvent(new Event('input', {bubbles: true}));", skip_from + 20)
        skipped = range(skip_from + 1, skip_from + 20)
        # the server is killed mid-session: labels made more than a second before are in the file
        killed = {}

        def kill_midway(s):
            if not killed and s["index"] >= skip_from + 20 + n // 6:
                killed["at"] = time.time() * 1000
                studio.kill()
                snap = os.path.join(args.work, "at-kill")
                os.makedirs(snap, exist_ok=True)
                for ext in ("", "-wal", "-shm"):
                    if os.path.exists(db + ext):
                        shutil.copy(db + ext, os.path.join(snap, "flight.db" + ext))
                killed["db"] = os.path.join(snap, "flight.db")

        until = skip_from + 20 + n // 6 + 30
        play_and_follow(d, person, until_index=until, on_step=kill_midway)
        check("db" in killed, "the server was killed during playback")
        log = label_log(d)
        at_kill = labels_of(killed["db"], "human")
        older = last_values([e for e in log if e["at"] < killed["at"] - 1000])
        lost = [i for i, v in older.items() if at_kill[i] is None or abs(at_kill[i] - v) > 1e-3]
        newer = [e for e in log if e["at"] >= killed["at"] - 1000 and e["at"] < killed["at"]]
        check(not lost, f"killing the server lost none of the {len(older)} labels made more than 1 s "
                        f"before (lost: {lost[:5]}); {len(newer)} were made in the last second")
        if args.screenshots:
            d.save_screenshot(os.path.join(args.screenshots, "relabel-server-gone.png"))
        check(state(d)["saveError"] is not None or state(d)["pending"] > 0,
              "the page says it cannot save while the server is down")

        # restarted on the same port, the server gets the page's pending labels
        studio = Studio(args.forestpilot, db, port=studio.port, log=os.path.join(args.work, "studio.log"))
        wait_for(d, "window.studio.state().pending === 0", 15)
        log = label_log(d)
        final_page = last_values(log)
        stored = labels_of(db, "human")
        mismatched = [i for i, v in final_page.items() if stored[i] is None or abs(stored[i] - v) > 1e-3]
        extra = [i for i, v in enumerate(stored) if v is not None and i not in final_page]
        check(not mismatched and not extra,
              f"the recording holds exactly the page's {len(final_page)} labels after the restart")
        check(all(stored[i] is None for i in skipped), "the 19 frames skipped on the timeline have no label")
        check(labellers_of(db, "human") == {"scripted"}, "labels are stored with the labeller's name")
        keys = key_log(d)[keys_before:]
        with open(os.path.join(args.work, "keys.json"), "w") as f:  # to study a failure
            json.dump({"keys": keys, "labels": log, "held": person.held}, f)
        lags = check_keys_arrived(keys, person.held)
        errors = check_labels_follow_keys(log, keys)
        median, p90 = errors[len(errors) // 2], errors[int(0.9 * (len(errors) - 1))]
        presses = len(person.held)
        check(presses >= 5 and median < 0.02 and p90 < 0.1,
              f"the labels follow the {presses} key presses (delivered in a median {lags[len(lags) // 2]:.0f} ms,"
              f" at most {lags[-1]:.0f} ms): the ramp the page's keys give within "
              f"{KEY_SLACK_MS} ms, to {median:.3f} (median) and {p90:.3f} (90th percentile)")
        pairs = [(stored[i], expert[i]) for i in final_page]
        r = correlation([p[0] for p in pairs], [p[1] for p in pairs])
        mae = statistics.fmean(abs(a - b) for a, b in pairs)
        check(r > 0.5 and mae < 0.3,
              f"the person's labels track the expert's (correlation {r:.2f}, mean error {mae:.3f})")

        # reopened, the page continues after the last labelled frame
        last = max(final_page)
        d.get(studio.url + "#relabel")
        wait_for(d, "window.studio && window.studio.ready")
        check(state(d)["index"] == last + 1, f"reopened, the page continues at frame {last + 2} of {n}")
        errors = console_errors(d)
        check(not errors, f"no errors in the browser's console {errors[:3]}")
    finally:
        d.quit()
        studio.stop()

    # beyond loopback, the page without its token is refused
    guarded = Studio(args.forestpilot, db, host="0.0.0.0", log=os.path.join(args.work, "studio.log"))
    try:
        base = f"http://127.0.0.1:{guarded.port}/"
        try:
            urllib.request.urlopen(base + "api/session")
            raise Failure("a request without the token was served")
        except urllib.error.HTTPError as e:
            check(e.code == 403, "bound to 0.0.0.0, a request without the token gets 403")
        token = guarded.url.split("token=")[1]
        d = browser()
        try:
            d.get(base + "?token=" + token + "#relabel")
            wait_for(d, "window.studio && window.studio.ready")
            check(state(d)["frames"] == n, "the page opened with the token works")
        finally:
            d.quit()
    finally:
        guarded.stop()
    return {}


# ------------------------------------------------------------------------------ controls


def controls(args):
    """The other inputs and controls: mouse, gamepad, rewind, slowdown."""
    db = os.path.join(args.work, "controls.db")
    run([args.forestpilot, "fly", "--world", "park", "--pilot", "expert", "--distance", "8",
         "--frames", "jpeg", "--out", db], stdout=subprocess.DEVNULL)
    studio = Studio(args.forestpilot, db, log=os.path.join(args.work, "studio.log"))
    d = browser()
    try:
        d.get(studio.url + "#relabel")
        wait_for(d, "window.studio && window.studio.ready")
        # the mouse: the command is the pointer's horizontal position over the image
        canvas = d.find_element("id", "relabel-canvas")
        width = canvas.size["width"]
        ActionChains(d).move_to_element_with_offset(canvas, -width // 4, 0).perform()  # a quarter left of centre
        time.sleep(0.2)
        s = state(d)
        check(s["device"] == "pointer" and abs(s["command"] - 0.5) < 0.05,
              f"the mouse a quarter of the width left of the centre commands {s['command']:.2f} (0.5)")
        # a gamepad (the Gamepad API, stubbed: headless Chromium has no device): stick half right
        d.execute_script(
            "navigator.getGamepads = () => [{connected: true, id: 'scripted', index: 0, mapping: 'standard',"
            " axes: [0.5, 0, 0, 0], buttons: Array.from({length: 16}, () => ({pressed: false, value: 0}))}];")
        time.sleep(0.3)
        s = state(d)
        check(s["device"] == "gamepad" and abs(s["command"] + 0.5) < 0.1,
              f"a gamepad's stick half right commands {s['command']:.2f} (-0.5)")
        d.execute_script("navigator.getGamepads = () => [];")
        # slowdown: frames per second at 1x and 5x slower (10 Hz control), from the page's own
        # times of the frame changes (each change labels the frame it replaces), so that the
        # window's edges do not count: a 2 s window at 2 frames/s holds 3 to 5 changes
        rates = {}
        for slowdown, window_s in (("1", 1.5), ("5", 3.5)):
            d.execute_script("const s = document.getElementById('slowdown'); s.value = arguments[0];"
                             "s.dispatchEvent(new Event('change', {bubbles: true}));", slowdown)
            d.execute_script("document.getElementById('home').click()")
            before = d.execute_script("return window.studio.labelLog.length")
            ActionChains(d).send_keys(" ").perform()
            time.sleep(window_s)
            ActionChains(d).send_keys(" ").perform()
            changes = d.execute_script("return window.studio.labelLog.slice(arguments[0])", before)
            times = [c["at"] for c in changes]
            rates[slowdown] = ((len(times) - 1) * 1000.0 / (times[-1] - times[0])
                               if len(times) >= 3 else 0.0)
        check(7.0 < rates["1"] < 11.0 and 1.5 < rates["5"] < 2.3,
              f"replayed at {rates['1']:.1f} frames/s at 1x and {rates['5']:.1f} at 5x slower (10 and 2)")
        # rewind 2 s while playing: 20 frames back, still playing; replayed frames are labelled again
        d.execute_script("const s = document.getElementById('slowdown'); s.value = '1';"
                         "s.dispatchEvent(new Event('change', {bubbles: true}));")
        d.execute_script("document.getElementById('home').click()")
        ActionChains(d).send_keys(" ").perform()
        time.sleep(3.0)
        before = state(d)["index"]
        ActionChains(d).send_keys(Keys.BACKSPACE).perform()
        after = state(d)
        check(after["playing"] and before - 22 <= after["index"] <= before - 18,
              f"rewinding 2 s went from frame {before + 1} to {after['index'] + 1}, still playing")
        time.sleep(1.0)
        log = label_log(d)
        counts = {}
        for e in log:
            counts[e["i"]] = counts.get(e["i"], 0) + 1
        check(any(c >= 2 for c in counts.values()), "frames replayed after the rewind were labelled again")
        ActionChains(d).send_keys(" ").perform()
        wait_for(d, "window.studio.state().pending === 0", 10)
        stored = labels_of(db, "human")
        final = last_values(log)
        check(all(abs(stored[i] - v) < 1e-3 for i, v in final.items()),
              "the recording keeps the last label of each frame replayed")
        errors = console_errors(d)
        check(not errors, f"no errors in the browser's console {errors[:3]}")
    finally:
        d.quit()
        studio.stop()


# ------------------------------------------------------------------------------ live


def live(args):
    """The live view of `fly --studio`: the person holds T and steers left, then lets go."""
    db = os.path.join(args.work, "live.db")
    fly = [args.forestpilot, "fly", "--world", "park", "--pilot", "straight", "--distance", "8", "--studio",
           "--studio-port", "0", "--labeller", "scripted", "--out", db]
    flight = Studio(args.forestpilot, None, log=os.path.join(args.work, "fly.log"), command=fly)
    d = browser()
    try:
        d.get(flight.url + "#live")
        wait_for(d, "window.studio && window.studio.ready && window.studio.state().live.flying", 30)
        check(state(d)["view"] == "live", "fly --studio shows the flight in the live view")
        time.sleep(1.5)
        hold_from = time.time()
        ActionChains(d).key_down("t").key_down(Keys.ARROW_LEFT).perform()
        time.sleep(1.0)
        if args.screenshots:
            d.save_screenshot(os.path.join(args.screenshots, "live-takeover.png"))
        shot = os.path.join(args.work, "live.png")
        d.find_element("id", "live-canvas").screenshot(shot)
        x = feedback_line_x(shot)
        time.sleep(1.0)
        ActionChains(d).key_up(Keys.ARROW_LEFT).key_up("t").perform()
        held_s = time.time() - hold_from
        check(x < 0.2, f"holding the left arrow, the person's line is at {x:.2f} of the width")
        flight.proc.wait(timeout=60)
        check(flight.proc.returncode == 0, "the flight ended normally")
    finally:
        d.quit()
        flight.stop()
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        taken = con.execute(
            "SELECT COUNT(*), MIN(l.value), MAX(l.value) FROM frames f JOIN labels l ON l.segment_id = f.segment_id "
            "AND l.frame_index = f.frame_index AND l.source = 'human' WHERE f.intervention = 1").fetchone()
        others = con.execute(
            "SELECT COUNT(*) FROM frames f LEFT JOIN labels l ON l.segment_id = f.segment_id "
            "AND l.frame_index = f.frame_index AND l.source = 'human' WHERE f.intervention = 0 "
            "AND l.value IS NOT NULL").fetchone()[0]
    finally:
        con.close()
    frames, lowest, highest = taken
    # 10 frames a second when the simulator keeps real time (a sanitized build may not)
    check(3 <= frames <= 10 * held_s + 3,
          f"the {held_s:.1f} s takeover is {frames} frames recorded as interventions, labelled by the person")
    check(lowest is not None and lowest >= 0 and highest > 0.8,
          f"their labels steer left, as the arrow held (from {lowest:.2f} to {highest:.2f})")
    check(others == 0, "frames the person did not take over have no label of theirs")

    # the emergency button ends the flight at once
    db2 = os.path.join(args.work, "emergency.db")
    fly[fly.index(db)] = db2
    fly[fly.index("8")] = "60"
    flight = Studio(args.forestpilot, None, log=os.path.join(args.work, "fly.log"), command=fly)
    d = browser()
    try:
        d.get(flight.url + "#live")
        wait_for(d, "window.studio && window.studio.ready && window.studio.state().live.flying", 30)
        pressed = time.time()
        d.find_element("id", "emergency").click()
        flight.proc.wait(timeout=30)
        check(time.time() - pressed < 10, f"the emergency button ended a 60 s flight {time.time() - pressed:.1f} s "
                                          f"after it was pressed")
        check(flight.proc.returncode != 0, f"and the command says so (exit status {flight.proc.returncode})")
    finally:
        d.quit()
        flight.stop()


# ------------------------------------------------------------------------------ teach


def count(db, sql):
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return con.execute(sql).fetchone()[0]
    finally:
        con.close()


def teach(args):
    """`dagger --teacher human` from start to end with nothing but the page: the person flies
    iteration 1, takes over once while policy-1 flies, relabels that flight, and the run trains
    policy-2 and ends."""
    out = os.path.join(args.work, "taught")
    cmd = [args.forestpilot, "dagger", "--teacher", "human", "--world", "park", "--iterations", "2",
           "--distance-per-iteration", "5", "--flights", "1", "--lambda", "10", "--studio-port", "0",
           "--labeller", "scripted", "--out", out]
    run_ = Studio(args.forestpilot, None, log=os.path.join(args.work, "dagger.log"), command=cmd)
    d = browser()
    try:
        d.get(run_.url)
        wait_for(d, "window.studio && window.studio.ready && window.studio.state().live.flying", 60)
        check(state(d)["view"] == "live", "dagger --teacher human opens on the live view: the person flies")
        for key in (Keys.ARROW_LEFT, Keys.ARROW_RIGHT):  # a demonstration: a little left, then right
            ActionChains(d).key_down(key).perform()
            time.sleep(0.8)
            ActionChains(d).key_up(key).perform()
            time.sleep(0.4)
        # policy-1 flies (iteration 2): the person takes over for a moment
        wait_for(d, "window.studio.state().live.flying && "
                    "document.getElementById('live-pilot').textContent === 'policy-1'", 60)
        time.sleep(1.0)
        ActionChains(d).key_down("t").key_down(Keys.ARROW_LEFT).perform()
        time.sleep(0.8)
        ActionChains(d).key_up(Keys.ARROW_LEFT).key_up("t").perform()
        # the flight over, the page switches to relabelling it
        wait_for(d, "window.studio.state().view === 'relabel' && window.studio.ready && "
                    "window.studio.state().frames > 0", 60)
        s = state(d)
        check(s["index"] == 0, f"the page switched to relabelling the policy's flight ({s['frames']} frames), "
                               f"from its first frame")
        if args.screenshots:
            d.save_screenshot(os.path.join(args.screenshots, "teach-relabel.png"))
        pattern = [0.5 if (k // 15) % 2 == 0 else -0.5 for k in range(s["frames"])]
        play_and_follow(d, Person(d, pattern))
        run_.proc.wait(timeout=120)
        check(run_.proc.returncode == 0, f"the run trained and ended once the flight was relabelled "
                                         f"(exit status {run_.proc.returncode})")
    finally:
        d.quit()
        run_.stop()
    it1, it2 = os.path.join(out, "iteration-1.db"), os.path.join(out, "iteration-2.db")
    check(os.path.exists(os.path.join(out, "policy-2.json")), "policy-2.json was trained on the person's labels")
    frames1 = count(it1, "SELECT COUNT(*) FROM frames")
    human1 = count(it1, "SELECT COUNT(*) FROM labels WHERE source = 'human' AND labeller = 'scripted'")
    pilot1 = count(it1, "SELECT MIN(pilot) FROM segments")
    check(frames1 > 0 and human1 == frames1 and pilot1 == "human",
          f"iteration 1: the person flew all {frames1} frames, each labelled with their command")
    frames2 = count(it2, "SELECT COUNT(*) FROM frames")
    human2 = count(it2, "SELECT COUNT(*) FROM labels WHERE source = 'human'")
    taken = count(it2, "SELECT COUNT(*) FROM frames WHERE intervention = 1")
    check(human2 == frames2 and taken > 0,
          f"iteration 2: {taken} frames taken over, all {frames2} labelled by the person")


# ------------------------------------------------------------------------------ full


def world_yaml(args, base):
    """The `base` preset seen by a 640x360 camera: the page's largest frames."""
    path = os.path.join(args.work, f"{base}-640x360.yaml")
    with open(path, "w") as f:
        f.write(f"name: {base}-640x360\nbase: {base}\ncamera: {{width: 640, height: 360, hfov_deg: 93, rate_hz: 15}}\n")
    return path


def per_failure(r):
    """'150.1 m per failure [41.5, 1239.2]' from an evaluation's JSON (its infinities are strings)."""
    low, high = (float(x) for x in r["distance_per_failure_95_m"])
    value = float(r["distance_per_failure_m"])
    shown = "no failure" if math.isinf(value) else f"{value:.1f} m per failure"
    return f"{shown} [{low:.1f}, {high:.1f}] ({r['failure_count']} in {r['distance_m']:.0f} m)"


def evaluate(args, policy, name):
    out = os.path.join(args.work, f"eval-{name}.json")
    # the park's test area, seen by the same 640x360 camera
    run([args.forestpilot, "evaluate", "--world", world_yaml(args, "park-test"), "--policy", policy,
         "--distance", str(args.eval_distance), "--seeds", "1-2", "--out", out], stdout=subprocess.DEVNULL)
    with open(out) as f:
        return json.load(f)


def full(args):
    db = os.path.join(args.work, "flight.db")
    # a 60 s flight in the park (1 m/s, two flights of 30 s; --flight-s) with 640x360 frames (the
    # AR.Drone 2's)
    run([args.forestpilot, "fly", "--world", world_yaml(args, "park"), "--pilot", "expert",
         "--distance", str(args.flight_s / 2), "--flights", "2",
         "--frames", "jpeg", "--out", db], stdout=subprocess.DEVNULL)
    expert = labels_of(db, "expert")
    n = len(expert)
    studio = Studio(args.forestpilot, db, log=os.path.join(args.work, "studio.log"))
    d = browser()
    result = {}
    try:
        start = time.time()
        d.get(studio.url + "#relabel")
        wait_for(d, "window.studio && window.studio.ready")
        loaded_s = time.time() - start
        person = Person(d, expert)
        shots = []

        def screenshot(s):
            if args.screenshots and not shots and s["index"] > n // 2 and abs(s["command"]) > 0.3:
                shots.append(d.save_screenshot(os.path.join(args.screenshots, "relabel-playing.png")))

        fps = play_and_follow(d, person, on_step=screenshot)
        wait_for(d, "window.studio.state().pending === 0", 15)
        person_s = time.time() - start
        stored = labels_of(db, "human")
        labelled = sum(v is not None for v in stored)
        result.update(frames=n, flight_s=round(n * 0.1, 1), loading_s=round(loaded_s, 2),
                      person_minutes=round(person_s / 60, 2), labelled=labelled,
                      fps_median=round(statistics.median(fps), 1), fps_min=round(min(fps), 1))
        print(json.dumps(result), flush=True)
        check(labelled >= n - 2, f"{labelled} of {n} frames labelled in one pass")
        # three times the flight, and 12 s to load and finish: 3.2 min for a minute of flight
        most_s = 3 * n * 0.1 + 12
        check(person_s <= most_s,
              f"relabelling a {n * 0.1:.0f} s flight at 1/3 speed took {person_s / 60:.2f} min of the person's time, "
              f"loading ({loaded_s:.1f} s) included (at most {most_s / 60:.2f})")
        check(statistics.median(fps) >= 30, f"the page drew at {statistics.median(fps):.0f} fps (median; min "
                                            f"{min(fps):.0f})")
        errors = console_errors(d)
        check(not errors, f"no errors in the browser's console {errors[:3]}")
    finally:
        d.quit()
        studio.stop()

    # the same labels, written directly: the person's command as the script saw each frame
    # replaced by the next (within one 10 ms look), into the recording by SQL, not by the page
    direct = [None] * n
    for i, command in person.replaced.items():
        if stored[i] is not None:
            direct[i] = command
    write_direct_labels(db, direct)
    written = sum(v is not None for v in direct)
    check(written >= n - 10, f"{written} of the person's labels written directly")
    difference = statistics.fmean(abs(stored[i] - v) for i, v in enumerate(direct) if v is not None)
    result["browser_vs_direct_mean_difference"] = round(difference, 4)
    check(difference < 0.1, f"the browser's labels and the same written directly differ by {difference:.3f} "
                            f"on average (the script's looks, 10 ms apart)")
    results = {}
    for source in ("human", "direct", "expert"):
        policy = os.path.join(args.work, f"policy-{source}.json")
        # lambda chosen on held-out flights for each, as anyone would train (or --lambda's)
        run([args.forestpilot, "train", "--data", db, "--label-source", source, "--out", policy,
             "--lambda", args.train_lambda, "--quiet"])
        results[source] = evaluate(args, policy, source)
    summary = {}
    for source, r in results.items():
        summary[source] = {k: r.get(k) for k in ("distance_m", "failure_count", "distance_per_failure_m",
                                                 "distance_per_failure_95_m", "imitation_mse")}
    result["policies"] = summary
    print(json.dumps(summary), flush=True)
    h, dr, ex = summary["human"], summary["direct"], summary["expert"]
    # within noise: the 95% intervals of the distance per failure overlap, imitation within 25 %
    (hl, hh), (dl, dh) = [[float(x) for x in r["distance_per_failure_95_m"]] for r in (h, dr)]
    check(hl <= dh and dl <= hh,
          f"distance per failure: browser's labels {per_failure(h)}, direct labels {per_failure(dr)} over "
          f"{h['distance_m']:.0f} m each: the 95% intervals overlap")
    # imitation is reported, not bounded: trained on one minute of flight, policies whose labels
    # differ by a few hundredths differ in imitation loss by a factor of up to 3 from run to run
    mh, md, me = h["imitation_mse"], dr["imitation_mse"], ex["imitation_mse"]
    print(f"imitation loss vs the expert on the test flights: browser's labels {mh:.4f}, the same written "
          f"directly {md:.4f}, the expert's labels {me:.4f}; {per_failure(ex)} on the expert's", flush=True)
    return result


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--forestpilot", required=True)
    p.add_argument("--work", required=True, help="scratch directory (emptied first)")
    p.add_argument("--mode", choices=("quick", "full"), default="quick")
    p.add_argument("--screenshots", help="also save the page's screenshots here (docs/teaching.md)")
    p.add_argument("--json", help="write the measurements here")
    p.add_argument("--eval-distance", type=float, default=150.0, help="full: test distance per seed (m)")
    p.add_argument("--flight-s", type=float, default=60.0, help="full: seconds of flight to relabel")
    p.add_argument("--train-lambda", default="auto", help="full: the policies' ridge strength (train --lambda)")
    args = p.parse_args()
    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    if args.screenshots:
        os.makedirs(args.screenshots, exist_ok=True)
    try:
        if args.mode == "quick":
            result = quick(args)
            controls(args)
            live(args)
            teach(args)
        else:
            result = full(args)
    except Failure as e:
        print(f"FAILED: {e}", file=sys.stderr, flush=True)
        return 1
    finally:
        # a check that failed, or a browser that could not start, leaves no server behind
        for started in STARTED:
            started.stop()
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    print("all checks passed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

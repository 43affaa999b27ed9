/*
 * forestpilot studio: the page of `forestpilot studio` and of `forestpilot fly|dagger --studio`.
 *
 * A person teaches the drone's controller (DAgger, Ross et al. ICRA 2013):
 *   #relabel  replays a recorded flight 1/slowdown of real time (3x slower by default). The person
 *             steers a vertical feedback line with the arrow keys, the mouse / touch or a gamepad;
 *             while playing, each frame is labelled with the person's command at the moment the
 *             next frame replaces it. Labels are saved every 0.5 s and when the page is hidden.
 *   #live     shows the flight's camera, the pilot's proposed command and the person's line; the
 *             person can hold a takeover, land, or stop the motors.
 *
 * Lateral commands are in [-1, 1], + = left, drawn at x = width/2 - command * width/2.
 * The page uses only the HTTP API of docs/studio-api.md and standard web APIs (no libraries).
 * Test hooks: window.studio = {state(), labelLog, keyLog, fps(), ready}.
 */
'use strict';

(() => {
  // ------------------------------------------------------------------------------ constants
  const PERSON_COLOUR = '#00e5ff';   // the person's feedback line
  const PILOT_COLOUR = '#ff9800';    // the vehicle's (relabel) or the pilot's (live) command
  const LINE_WIDTH_PX = 3;           // on screen, whatever the canvas' scale
  const KEY_RATE_OUT = 2.5;          // command / s toward +-1 while an arrow key is held
  const KEY_RATE_BACK = 3.0;         // command / s back toward 0 (a spring-centred stick)
  const DEAD_ZONE = 0.08;            // gamepad axes[0]
  const PAD_BUTTON_A = 0;            // relabel: play / pause; live: hold to take over
  const PAD_BUTTON_B = 1;            // live: emergency stop
  const REWIND_S = 2;                // flight time rewound by Backspace / R
  const PRELOAD_AHEAD = 40;          // frames decoded ahead of the playhead
  const MAX_IMAGE_LOADS = 4;         // leaves browser connections for the label POSTs
  const SAVE_PERIOD_MS = 500;
  const SESSION_PERIOD_MS = 2000;  // how often the page looks for recordings added or removed
  const SAVE_BATCH = 3000;           // labels per POST (keepalive bodies are limited to 64 KiB)
  const INPUT_PERIOD_MS = 100;       // live input is re-sent at least this often
  const INPUT_MIN_GAP_MS = 30;       // ... and at most this often for command changes alone
  const PULSE_MS = 500;              // emergency / land are sent as true this long (the server latches)
  const FPS_WINDOW_MS = 2000;

  const $ = (id) => document.getElementById(id);
  const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
  const round4 = (v) => Math.round(v * 1e4) / 1e4;
  const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

  // ------------------------------------------------------------------------------ HTTP
  // Away from 127.0.0.1 the server wants the token of the page's own address (API "Access").
  const token = new URLSearchParams(location.search).get('token');

  function withToken(url) {
    if (!token) return url;
    return url + (url.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token);
  }

  function api(url, options = {}) {
    const headers = Object.assign({}, options.headers);
    if (token) headers['X-Forestpilot-Token'] = token;
    return fetch(url, Object.assign({}, options, { headers }));
  }

  function postJson(url, body, keepalive = false) {
    return api(url, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify(body),
      keepalive,
    });
  }

  /** The server's {"error": ...} text of a failed response, or its status. */
  async function errorText(response) {
    try {
      const body = await response.json();
      if (body && body.error) return String(body.error);
    } catch (_) { /* not JSON */ }
    return `HTTP ${response.status} ${response.statusText}`.trim();
  }

  async function getJson(url) {
    const response = await api(url);
    if (!response.ok) throw new Error(await errorText(response));
    return response.json();
  }

  /** Decodes an image for drawImage: an ImageBitmap, or an <img> without createImageBitmap. */
  async function decodeImage(blob) {
    if (window.createImageBitmap) return createImageBitmap(blob);
    const url = URL.createObjectURL(blob);
    try {
      const img = new Image();
      img.src = url;
      await img.decode();
      return img;
    } finally {
      URL.revokeObjectURL(url);
    }
  }

  function releaseImage(image) {
    if (image && image.close) image.close();
  }

  // ------------------------------------------------------------------------------ page state
  let session = null;      // GET /api/session
  let view = null;         // 'relabel' | 'live' | null
  let ready = false;       // session and frames loaded, first image drawn (window.studio.ready)

  /** The person's command, whichever device produces it; the most recently used device wins. */
  const person = {
    command: 0,
    device: 'keys',        // 'keys' | 'pointer' | 'gamepad'
    left: false,           // ArrowLeft held
    right: false,          // ArrowRight held
    padCommand: 0,         // the stick's command when the gamepad was last in use
    padButtons: [],        // buttons held at the last poll
    pointer: null,         // last pointer position, to ignore moves that are not moves
  };

  /** The relabelling view. */
  const rl = {
    recording: null,       // the session's entry of the recording shown
    frames: [],            // GET .../frames
    labels: new Map(),     // frame index -> label (the server's and this page's)
    index: 0,              // the frame shown
    playing: false,
    slowdown: 3,
    shownAt: 0,            // performance.now() when frame `index` began its display time
    holding: false,        // its display time is over but the next frame is not decoded yet
    images: new Map(),     // frame index -> {status: loading|ready|missing|error, image, retryAt}
    loads: 0,              // image requests in flight
  };
  const pendingByRecording = new Map();  // recording id -> Map(frame index -> label) not saved yet
  const saving = { inFlight: false, error: null };
  const labelLog = [];                   // every label this page made: {i, value, at}
  const keyLog = [];                     // every arrow key change it received: {key, down, at}

  /** The live view. */
  const live = {
    seq: 0,
    step: null,            // the last X-Forestpilot-Step
    image: null,
    answered: false,       // the first long poll came back
    waiting: true,         // no step lately, or not flying
    error: null,
    polling: false,
    takeoverKeys: new Set(),  // 't' / 'Shift' held
    takeoverButton: false,    // the on-screen button held
    emergencyUntil: 0,
    landUntil: 0,
    notice: '',            // 'emergency stop sent', shown a few seconds
    noticeUntil: 0,
    sent: null,            // the last input POSTed, and when
    sentAt: -Infinity,
    inFlight: 0,
    inputError: null,
  };

  // ------------------------------------------------------------------------------ input devices
  function rampKeys(dt) {
    const target = person.left === person.right ? 0 : (person.left ? 1 : -1);
    const step = (target === 0 ? KEY_RATE_BACK : KEY_RATE_OUT) * dt;
    const gap = target - person.command;
    person.command = Math.abs(gap) <= step ? target : person.command + Math.sign(gap) * step;
  }

  function onPointerMove(event) {
    const last = person.pointer;
    if (last && last.x === event.clientX && last.y === event.clientY) return;  // synthetic move
    person.pointer = { x: event.clientX, y: event.clientY };
    const box = event.currentTarget.getBoundingClientRect();
    if (box.width <= 0) return;
    person.command = clamp(1 - 2 * (event.clientX - box.left) / box.width, -1, 1);
    person.device = 'pointer';
  }

  function firstGamepad() {
    let pads = [];
    try {
      pads = navigator.getGamepads ? navigator.getGamepads() : [];
    } catch (_) {
      return null;  // not allowed here (e.g. an insecure context)
    }
    for (const pad of pads) if (pad && pad.connected) return pad;
    return null;
  }

  /** Polls the gamepad; the stick takes over when it moves. Returns the buttons newly pressed. */
  function pollGamepad() {
    const pad = firstGamepad();
    if (!pad) {
      person.padButtons = [];
      if (person.device === 'gamepad') person.device = 'keys';  // unplugged: spring back to 0
      return [];
    }
    const axis = pad.axes.length ? pad.axes[0] : 0;
    const beyond = Math.max(0, Math.abs(axis) - DEAD_ZONE) / (1 - DEAD_ZONE);
    const command = clamp(-Math.sign(axis) * beyond, -1, 1);  // stick left (negative) = + command
    if (person.device === 'gamepad' || Math.abs(command - person.padCommand) > 0.02) {
      person.device = 'gamepad';
      person.padCommand = command;
      person.command = command;
    }
    const held = pad.buttons.map((b) => b.pressed);
    const pressed = held.flatMap((down, i) => (down && !person.padButtons[i] ? [i] : []));
    person.padButtons = held;
    return pressed;
  }

  function updatePerson(dt) {
    for (const button of pollGamepad()) {
      if (view === 'relabel' && button === PAD_BUTTON_A) togglePlay();
      if (view === 'live' && button === PAD_BUTTON_B) pulse('emergency');
    }
    if (person.device === 'keys') rampKeys(dt);
  }

  /** Keys held (the page keeps their state; key repeat is ignored). */
  function onKeyDown(event) {
    if (event.ctrlKey || event.metaKey || event.altKey) return;
    const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
    if (key === 'ArrowLeft' || key === 'ArrowRight') {
      if (!event.repeat) keyLog.push({ key, down: true, at: Date.now() });
      if (key === 'ArrowLeft') person.left = true; else person.right = true;
      person.device = 'keys';
    } else if (view === 'relabel' && (key === ' ' || key === 'Backspace' || key === 'r' || key === 'Home')) {
      if (!event.repeat) {
        if (key === ' ') togglePlay();
        else if (key === 'Home') seek(0);
        else rewind();
      }
    } else if (view === 'live' && (key === 't' || key === 'Shift')) {
      live.takeoverKeys.add(key);
    } else if (view === 'live' && key === 'e') {
      pulse('emergency');
    } else if (view === 'live' && key === 'l') {
      pulse('land');
    } else if (key !== ' ') {
      return;  // not ours; Space is swallowed so it never presses a focused button
    }
    event.preventDefault();
  }

  function onKeyUp(event) {
    const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
    if (key === 'ArrowLeft' || key === 'ArrowRight') keyLog.push({ key, down: false, at: Date.now() });
    if (key === 'ArrowLeft') person.left = false;
    else if (key === 'ArrowRight') person.right = false;
    else if (key === 't' || key === 'Shift') live.takeoverKeys.delete(key);
    else if (key !== ' ') return;
    event.preventDefault();
  }

  /** Leaving the window: nothing stays held. */
  function releaseAll() {
    if (person.left || person.right) keyLog.push({ key: 'all', down: false, at: Date.now() });
    person.left = person.right = false;
    live.takeoverKeys.clear();
    live.takeoverButton = false;
  }

  // ------------------------------------------------------------------------------ drawing
  const canvases = {
    relabel: { canvas: null, ctx: null, scale: 1, sourceWidth: 320, sourceHeight: 240 },
    live: { canvas: null, ctx: null, scale: 1, sourceWidth: 320, sourceHeight: 240 },
  };

  /**
   * Fits a canvas to its stage, keeping the camera's aspect ratio. The canvas is backed at the
   * size it is shown (times the screen's pixel ratio), and frames are scaled into it, so the lines
   * drawn over them stay sharp however small the camera image is.
   */
  function fitCanvas(c) {
    const stage = c.canvas.parentElement;
    const s = Math.min(stage.clientWidth / c.sourceWidth, stage.clientHeight / c.sourceHeight);
    if (!(s > 0)) return;
    const cssWidth = Math.floor(c.sourceWidth * s);
    const cssHeight = Math.floor(c.sourceHeight * s);
    const ratio = window.devicePixelRatio || 1;
    c.canvas.style.width = cssWidth + 'px';
    c.canvas.style.height = cssHeight + 'px';
    c.canvas.width = Math.max(1, Math.round(cssWidth * ratio));
    c.canvas.height = Math.max(1, Math.round(cssHeight * ratio));
    c.scale = ratio;  // canvas pixels per CSS pixel
  }

  /** The camera's frame size (the canvas keeps its aspect ratio). */
  function setCanvasSize(c, width, height) {
    if (c.sourceWidth === width && c.sourceHeight === height) return;
    c.sourceWidth = width;
    c.sourceHeight = height;
    fitCanvas(c);
  }

  function drawPlaceholder(c, text) {
    const { ctx, canvas } = c;
    ctx.fillStyle = '#15191e';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    drawCaption(c, text);
  }

  function drawCaption(c, text) {
    const { ctx, canvas } = c;
    const size = Math.round(16 * c.scale);
    ctx.fillStyle = 'rgba(0, 0, 0, 0.55)';
    ctx.fillRect(0, canvas.height / 2 - size, canvas.width, size * 2);
    ctx.fillStyle = '#e4e7eb';
    ctx.font = `${size}px system-ui, sans-serif`;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText(text, canvas.width / 2, canvas.height / 2);
  }

  function commandX(canvas, command) {
    return canvas.width / 2 - clamp(command, -1, 1) * canvas.width / 2;
  }

  /** A full-height vertical line at a command, with a dark edge so it shows on any image. */
  function drawLine(c, command, colour, dashed) {
    const { ctx, canvas } = c;
    const width = LINE_WIDTH_PX * c.scale;
    const x = clamp(commandX(canvas, command), width / 2, canvas.width - width / 2);
    ctx.setLineDash(dashed ? [10 * c.scale, 7 * c.scale] : []);
    ctx.beginPath();
    ctx.moveTo(x, 0);
    ctx.lineTo(x, canvas.height);
    ctx.strokeStyle = 'rgba(0, 0, 0, 0.6)';
    ctx.lineWidth = width + 2 * c.scale;
    ctx.stroke();
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.stroke();
    ctx.setLineDash([]);
  }

  /** A small tick at the top edge where the frame's existing label is. */
  function drawLabelTick(c, label) {
    const { ctx, canvas } = c;
    const x = commandX(canvas, label);
    const s = 7 * c.scale;
    ctx.beginPath();
    ctx.moveTo(x - s, 0);
    ctx.lineTo(x + s, 0);
    ctx.lineTo(x, 1.6 * s);
    ctx.closePath();
    ctx.fillStyle = '#ffffff';
    ctx.fill();
  }

  /** Sets an element's text (and class) only when it changes: no layout work per frame. */
  function show(el, text, className) {
    if (el.textContent !== text) el.textContent = text;
    if (className !== undefined && el.className !== className) el.className = className;
  }

  // ------------------------------------------------------------------------------ relabelling
  const framePeriodMs = () => rl.recording.control_period_s * rl.slowdown * 1000;
  const rewindFrames = () => Math.max(1, Math.round(REWIND_S / rl.recording.control_period_s));
  const keepBehind = () => Math.min(rewindFrames(), 30) + 3;

  function pendingFor(id) {
    if (!pendingByRecording.has(id)) pendingByRecording.set(id, new Map());
    return pendingByRecording.get(id);
  }

  function pendingCount() {
    let n = 0;
    for (const pending of pendingByRecording.values()) n += pending.size;
    return n;
  }

  async function loadRecording(id) {
    const recording = session.recordings.find((r) => r.id === id);
    setPlaying(false);
    for (const entry of rl.images.values()) releaseImage(entry.image);
    rl.images.clear();
    rl.recording = recording;
    rl.frames = [];
    rl.labels = new Map();
    rl.index = 0;
    setCanvasSize(canvases.relabel, recording.width, recording.height);
    show($('recording-name'), session.recordings.length > 1 ? '' : recording.name);

    let frames;
    for (;;) {
      try {
        frames = (await getJson(`/api/recordings/${id}/frames`)).frames;
        break;
      } catch (error) {
        showMessage(`could not load the frames of ${recording.name}: ${error.message}; retrying`);
        await sleep(2000);
      }
      if (rl.recording !== recording) return;  // another recording was chosen meanwhile
    }
    if (rl.recording !== recording) return;
    showMessage('');
    rl.frames = frames;
    frames.forEach((f, i) => { if (f.label !== null && f.label !== undefined) rl.labels.set(i, f.label); });
    for (const [i, value] of pendingFor(id)) rl.labels.set(i, value);  // unsaved, from an earlier visit
    $('timeline').max = String(Math.max(0, frames.length - 1));
    seek(resumeIndex());
  }

  /**
   * Where reopening continues: after the last frame (in list order) labelled by relabelling. A
   * takeover's frames are labelled while flying (interventions), so they do not count: a flight
   * the person took over in is still relabelled from its start.
   */
  function resumeIndex() {
    let last = -1;
    for (const i of rl.labels.keys()) if (!rl.frames[i].intervention) last = Math.max(last, i);
    return Math.min(last + 1, Math.max(0, rl.frames.length - 1));
  }

  function frameReady(i) {
    if (!rl.frames[i].image) return true;  // nothing to wait for: a placeholder is drawn
    const entry = rl.images.get(i);
    return !!entry && (entry.status === 'ready' || entry.status === 'missing');
  }

  /** Shows frame i; the frame it replaces gets no label (seeking, rewinding, scrubbing). */
  function seek(i) {
    if (!rl.frames.length) return;
    rl.index = clamp(i, 0, rl.frames.length - 1);
    rl.shownAt = performance.now();
    rl.holding = false;
  }

  function setPlaying(on) {
    rl.playing = on && rl.frames.length > 0;
    rl.shownAt = performance.now();  // a resumed frame gets its whole display time again
    rl.holding = false;
    show($('play'), rl.playing ? '❚❚ Pause' : '▶ Play');
  }

  function togglePlay() {
    setPlaying(!rl.playing);
  }

  function rewind() {
    seek(rl.index - rewindFrames());
  }

  function labelFrame(i, command) {
    const value = round4(clamp(command, -1, 1));
    rl.labels.set(i, value);
    pendingFor(rl.recording.id).set(i, value);
    labelLog.push({ i, value, at: Date.now() });
  }

  /**
   * Each frame is shown for control_period_s * slowdown. When the next frame replaces it, it is
   * labelled with the person's command of that moment. The clock holds while a frame is not
   * decoded, so a label always belongs to a frame that was on screen for its whole time.
   */
  function advancePlayback(now) {
    if (!rl.playing) return;
    if (!frameReady(rl.index)) {
      rl.shownAt = now;  // its display time starts once it is drawn
      return;
    }
    const duration = framePeriodMs();
    const due = rl.shownAt + duration;
    if (now < due) return;
    const last = rl.index >= rl.frames.length - 1;
    if (!last && !frameReady(rl.index + 1)) {
      rl.holding = true;
      return;
    }
    // Frames without a camera image get no label: nobody saw anything to react to.
    const entry = rl.images.get(rl.index);
    if (entry && entry.status === 'ready') labelFrame(rl.index, person.command);
    if (last) {
      setPlaying(false);
      return;
    }
    rl.index += 1;
    // Keep the schedule exact (no drift), unless the clock was held or the page fell behind.
    rl.shownAt = rl.holding || now - due > duration ? now : due;
    rl.holding = false;
  }

  // -- images: decoded ahead of the playhead, dropped behind it
  async function loadImage(i) {
    const recording = rl.recording;
    const entry = { status: 'loading', image: null, retryAt: 0 };
    rl.images.set(i, entry);
    rl.loads += 1;
    try {
      const response = await api(withToken(`/api/recordings/${recording.id}/images/${i}`));
      if (response.status === 404) {
        entry.status = 'missing';
      } else if (!response.ok) {
        throw new Error(await errorText(response));
      } else {
        entry.image = await decodeImage(await response.blob());
        entry.status = 'ready';
      }
    } catch (_) {
      entry.status = 'error';
      entry.retryAt = performance.now() + 1000;
    } finally {
      rl.loads -= 1;
    }
    if (rl.recording !== recording || rl.images.get(i) !== entry) releaseImage(entry.image);  // dropped
  }

  function preload(now) {
    const n = rl.frames.length;
    if (!n) return;
    const lo = Math.max(0, rl.index - keepBehind());
    const hi = Math.min(n - 1, rl.index + PRELOAD_AHEAD);
    for (const [i, entry] of rl.images) {
      if (i < lo || i > hi) {
        rl.images.delete(i);
        releaseImage(entry.image);
      }
    }
    const want = (i) => {
      if (!rl.frames[i].image) return;
      const entry = rl.images.get(i);
      if (!entry || (entry.status === 'error' && now >= entry.retryAt)) loadImage(i);
    };
    // Nearest first: the frame shown, then ahead, then behind.
    for (let i = rl.index; i <= hi && rl.loads < MAX_IMAGE_LOADS; i++) want(i);
    for (let i = rl.index - 1; i >= lo && rl.loads < MAX_IMAGE_LOADS; i--) want(i);
  }

  function drawRelabel() {
    const c = canvases.relabel;
    const frame = rl.frames[rl.index];
    const entry = rl.images.get(rl.index);
    if (!frame) {
      drawPlaceholder(c, rl.recording ? 'loading the frames…' : '');
    } else if (entry && entry.status === 'ready') {
      c.ctx.drawImage(entry.image, 0, 0, c.canvas.width, c.canvas.height);
    } else if (!frame.image || (entry && entry.status === 'missing')) {
      drawPlaceholder(c, 'no camera frame recorded');
    } else {
      drawPlaceholder(c, `loading frame ${rl.index + 1}…`);
    }
    if (frame) {
      drawLine(c, frame.command, PILOT_COLOUR, true);
      const label = rl.labels.get(rl.index);
      if (label !== undefined) drawLabelTick(c, label);
    }
    drawLine(c, person.command, PERSON_COLOUR, false);
    if (rl.recording && rl.frames.length && frameReady(rl.index)) ready = true;
  }

  function saveStatus() {
    if (saving.error) return [`not saved: ${saving.error}, retrying`, 'save bad'];
    if (pendingCount() > 0) return ['saving...', 'save busy'];
    return ['saved', 'save'];
  }

  function updateRelabelText() {
    const n = rl.frames.length;
    show($('frame-status'),
      `frame ${n ? rl.index + 1 : 0} of ${n}, ${rl.labels.size} labelled`);
    const [text, className] = saveStatus();
    const status = $('save-status');
    show(status, text, className);
    if (status.title !== text) status.title = text;
    const timeline = $('timeline');
    if (Number(timeline.value) !== rl.index) timeline.value = String(rl.index);
  }

  // -- saving: every 0.5 s, one request at a time; labels leave `pending` only once written
  async function postLabels(id, pending, keepalive) {
    const batch = [...pending].slice(0, SAVE_BATCH);
    try {
      const response = await postJson(`/api/recordings/${id}/labels`, { labels: batch }, keepalive);
      if (!response.ok) {
        saving.error = await errorText(response);
        return;
      }
      for (const [i, value] of batch) if (pending.get(i) === value) pending.delete(i);
      saving.error = null;
    } catch (error) {
      saving.error = error.message || String(error);
    }
  }

  async function saveLabels() {
    if (saving.inFlight) return;
    saving.inFlight = true;
    try {
      for (const [id, pending] of pendingByRecording) if (pending.size) await postLabels(id, pending, false);
    } finally {
      saving.inFlight = false;
    }
  }

  /** The page may be going away: send what is pending with keepalive, and let go of the drone. */
  function flushOnHide() {
    for (const [id, pending] of pendingByRecording) if (pending.size) postLabels(id, pending, true);
    if (view === 'live') {
      releaseAll();
      sendInput(liveInput(performance.now()), performance.now(), true);
    }
  }

  // ------------------------------------------------------------------------------ live view
  async function pollLive() {
    if (live.polling) return;
    live.polling = true;
    while (view === 'live') {
      try {
        const response = await api(`/api/live/frame?after=${live.seq}`);
        live.answered = true;
        if (response.status === 204) {
          live.waiting = true;
          live.error = null;
          continue;
        }
        if (!response.ok) throw new Error(await errorText(response));
        const step = JSON.parse(response.headers.get('X-Forestpilot-Step'));
        const image = await decodeImage(await response.blob());
        releaseImage(live.image);
        live.image = image;
        live.step = step;
        live.seq = step.seq;
        live.waiting = !step.flying;
        live.error = null;
      } catch (error) {
        live.answered = true;
        live.error = error.message || String(error);
        await sleep(1000);
      }
    }
    live.polling = false;
  }

  const takeoverHeld = () =>
    live.takeoverKeys.size > 0 || live.takeoverButton || !!person.padButtons[PAD_BUTTON_A];

  /** Emergency and land: sent as true for PULSE_MS (the server latches them). */
  function pulse(what) {
    if (view !== 'live') return;
    const now = performance.now();
    if (what === 'emergency') live.emergencyUntil = now + PULSE_MS;
    else live.landUntil = now + PULSE_MS;
    live.notice = what === 'emergency' ? 'emergency stop sent' : 'land sent';
    live.noticeUntil = now + 5000;
  }

  function liveInput(now) {
    return {
      command: round4(person.command),
      takeover: takeoverHeld(),
      emergency: now < live.emergencyUntil,
      land: now < live.landUntil,
    };
  }

  /** POSTs the input on every change (command changes at most every 30 ms) and every 0.1 s. */
  function tickLiveInput(now) {
    const input = liveInput(now);
    const last = live.sent;
    const flagsChanged = !last || input.takeover !== last.takeover ||
      input.emergency !== last.emergency || input.land !== last.land;
    const since = now - live.sentAt;
    const moved = !last || input.command !== last.command;
    if (flagsChanged || (!live.inFlight && ((moved && since >= INPUT_MIN_GAP_MS) || since >= INPUT_PERIOD_MS))) {
      sendInput(input, now, false);
    }
  }

  async function sendInput(input, now, keepalive) {
    live.sent = input;
    live.sentAt = now;
    live.inFlight += 1;
    try {
      const response = await postJson('/api/live/input', input, keepalive);
      live.inputError = response.ok ? null : await errorText(response);
    } catch (error) {
      live.inputError = error.message || String(error);
    } finally {
      live.inFlight -= 1;
    }
  }

  function drawLive() {
    const c = canvases.live;
    if (live.image) {
      setCanvasSize(c, live.image.width, live.image.height);
      c.ctx.drawImage(live.image, 0, 0, c.canvas.width, c.canvas.height);
    } else {
      drawPlaceholder(c, '');
    }
    if (live.waiting) {
      c.ctx.fillStyle = 'rgba(16, 19, 23, 0.5)';  // dim the last image between flights
      c.ctx.fillRect(0, 0, c.canvas.width, c.canvas.height);
      drawCaption(c, 'waiting for a flight');
    }
    else if (live.step && live.step.policy !== null && live.step.policy !== undefined) {
      drawLine(c, live.step.policy, PILOT_COLOUR, true);
    }
    drawLine(c, person.command, PERSON_COLOUR, false);
    if (live.answered) ready = true;
  }

  function updateLiveText() {
    const step = live.step;
    const held = takeoverHeld();
    $('banner').hidden = !held;
    const button = $('takeover');
    if (button.getAttribute('aria-pressed') !== String(held)) button.setAttribute('aria-pressed', String(held));
    show($('live-pilot'), step ? step.pilot : '–');
    show($('live-flight'), step ? step.flight : '–');
    show($('live-time'), step ? `${step.t.toFixed(1)} s` : '–');
    let status = ['flying', 'save'];
    if (live.error) status = [`no video: ${live.error}, retrying`, 'save bad'];
    else if (live.inputError) status = [`input not accepted: ${live.inputError}`, 'save bad'];
    else if (live.waiting) status = ['waiting for a flight', 'save busy'];
    else if (step && step.takeover) status = ['you are flying', 'save'];
    if (performance.now() < live.noticeUntil) status[0] += ` · ${live.notice}`;
    show($('live-status'), status[0], status[1]);
  }

  // ------------------------------------------------------------------------------ views
  function availableViews() {
    const views = [];
    if (session.recordings.length) views.push('relabel');
    if (session.live) views.push('live');
    return views;
  }

  /** Shows the view the hash names, or the default one. */
  function route() {
    const views = availableViews();
    const wanted = location.hash.slice(1);
    const next = views.includes(wanted) ? wanted : (views[0] || null);
    if (next === view) return;
    if (view === 'relabel') setPlaying(false);
    if (view === 'live') {
      releaseAll();
      sendInput(liveInput(performance.now()), performance.now(), false);  // give control back now
    }
    view = next;
    for (const name of ['relabel', 'live']) {
      $(`view-${name}`).hidden = name !== view;
      const tab = $(`tab-${name}`);
      if (name === view) tab.setAttribute('aria-current', 'page'); else tab.removeAttribute('aria-current');
    }
    if (!view) {
      showMessage('nothing to show: this session has no recordings and no live flight');
      return;
    }
    fitCanvas(canvases[view]);
    if (view === 'relabel' && !rl.recording) loadRecording(session.recordings[0].id);
    if (view === 'live') pollLive();
  }

  function showMessage(text) {
    const el = $('message');
    show(el, text);
    el.hidden = !text;
  }

  // ------------------------------------------------------------------------------ animation
  let lastTick = null;
  let firstTick = null;
  const tickTimes = [];

  function tick(now) {
    const dt = lastTick === null ? 0 : Math.min(0.1, (now - lastTick) / 1000);
    lastTick = now;
    if (firstTick === null) firstTick = now;
    updatePerson(dt);
    if (view === 'relabel') {
      advancePlayback(now);
      preload(now);
      drawRelabel();
      updateRelabelText();
    } else if (view === 'live') {
      tickLiveInput(now);
      drawLive();
      updateLiveText();
    }
    tickTimes.push(now);
    while (tickTimes.length && tickTimes[0] < now - FPS_WINDOW_MS) tickTimes.shift();
    requestAnimationFrame(tick);
  }

  function fps() {
    if (firstTick === null) return 0;
    const now = performance.now();
    const recent = tickTimes.filter((t) => t >= now - FPS_WINDOW_MS).length;
    const span = Math.min(FPS_WINDOW_MS, now - firstTick);
    return span > 0 ? (recent * 1000) / span : 0;
  }

  // ------------------------------------------------------------------------------ start
  function bindControls() {
    for (const name of ['relabel', 'live']) {
      const c = canvases[name];
      c.canvas = $(`${name}-canvas`);
      c.ctx = c.canvas.getContext('2d');
      c.canvas.addEventListener('pointermove', onPointerMove);
      c.canvas.addEventListener('pointerdown', onPointerMove);
      new ResizeObserver(() => fitCanvas(c)).observe($(`${name}-stage`));
    }
    window.addEventListener('keydown', onKeyDown);
    window.addEventListener('keyup', onKeyUp);
    window.addEventListener('blur', releaseAll);
    window.addEventListener('pagehide', flushOnHide);
    document.addEventListener('visibilitychange', () => {
      if (!document.hidden) return;
      setPlaying(false);  // nobody is watching: a frame must not be labelled now
      flushOnHide();
    });

    $('play').addEventListener('click', togglePlay);
    $('rewind').addEventListener('click', rewind);
    $('home').addEventListener('click', () => seek(0));
    const timeline = $('timeline');
    timeline.addEventListener('pointerdown', () => setPlaying(false));
    timeline.addEventListener('input', () => {
      setPlaying(false);
      seek(Number(timeline.value));
    });
    $('slowdown').addEventListener('change', (event) => {
      rl.slowdown = Number(event.target.value);
      event.target.blur();
    });
    $('recording').addEventListener('change', (event) => {
      loadRecording(Number(event.target.value));
      event.target.blur();
    });

    const takeover = $('takeover');
    takeover.addEventListener('pointerdown', (event) => {
      live.takeoverButton = true;
      takeover.setPointerCapture(event.pointerId);
    });
    for (const type of ['pointerup', 'pointercancel', 'lostpointercapture']) {
      takeover.addEventListener(type, () => { live.takeoverButton = false; });
    }
    takeover.addEventListener('contextmenu', (event) => event.preventDefault());  // long touch
    $('emergency').addEventListener('pointerdown', () => pulse('emergency'));
    $('emergency').addEventListener('click', () => pulse('emergency'));  // keyboard activation
    $('land').addEventListener('click', () => pulse('land'));
  }

  function setUpSession() {
    show($('labeller'), session.labeller || '–');
    const slowdown = clamp(Math.round(Number(session.slowdown) || 3), 1, 5);
    rl.slowdown = slowdown;
    $('slowdown').value = String(slowdown);
    const picker = $('recording');
    picker.length = 0;
    for (const r of session.recordings) picker.add(new Option(`${r.name} (${r.frames} frames)`, String(r.id)));
    if (rl.recording) picker.value = String(rl.recording.id);
    $('recording-picker').hidden = session.recordings.length < 2;
    $('tabs').hidden = !(session.recordings.length && session.live);
  }

  /**
   * Follows the session as it changes: `dagger --teacher human` adds the flight to relabel when
   * the policy has flown it (the page then switches to relabelling, unless a flight is on), and
   * removes it once it is labelled (the page goes back to the live view).
   */
  async function refreshSession() {
    let next;
    try {
      next = await getJson('/api/session');
    } catch (error) {
      return;  // the studio is away for a moment: keep what is shown
    }
    next.recordings = next.recordings || [];
    const ids = (s) => s.recordings.map((r) => r.id).join(',');
    const added = next.recordings.some((r) => !session.recordings.some((o) => o.id === r.id));
    const changed = ids(next) !== ids(session) || next.live !== session.live;
    session = next;
    if (!changed) return;
    // a recording the studio no longer offers takes no more labels (DAgger has what it needed)
    for (const id of pendingByRecording.keys()) {
      if (!session.recordings.some((r) => r.id === id)) pendingByRecording.delete(id);
    }
    if (pendingCount() === 0) saving.error = null;
    if (rl.recording && !session.recordings.some((r) => r.id === rl.recording.id)) {
      setPlaying(false);
      rl.recording = null;
      rl.frames = [];
    }
    setUpSession();
    if (added && view !== 'relabel' && !(live.step && live.step.flying)) {
      history.replaceState(null, '', '#relabel');
    } else if (!session.recordings.length && session.live) {
      history.replaceState(null, '', '#live');
    }
    route();
    if (view === 'relabel' && !rl.recording && session.recordings.length) {
      loadRecording(session.recordings[0].id);
    }
  }

  async function start() {
    bindControls();
    requestAnimationFrame(tick);
    for (;;) {
      try {
        session = await getJson('/api/session');
        session.recordings = session.recordings || [];
        break;
      } catch (error) {
        showMessage(`could not reach the studio: ${error.message}; retrying`);
        await sleep(2000);
      }
    }
    showMessage('');
    setUpSession();
    window.addEventListener('hashchange', route);
    route();
    setInterval(saveLabels, SAVE_PERIOD_MS);
    setInterval(refreshSession, SESSION_PERIOD_MS);
  }

  // ------------------------------------------------------------------------------ test hooks
  window.studio = {
    state() {
      const step = live.step;
      return {
        view,
        recording: rl.recording ? rl.recording.id : null,
        index: rl.index,
        frames: rl.frames.length,
        labelled: rl.labels.size,
        playing: rl.playing,
        slowdown: rl.slowdown,
        command: person.command,
        device: person.device,
        pending: pendingCount(),
        saveError: saving.error,
        live: {
          seq: live.seq,
          takeover: takeoverHeld(),
          policy: step ? step.policy : null,
          flying: step ? !!step.flying : false,
        },
      };
    },
    get labelLog() { return labelLog; },
    get keyLog() { return keyLog; },
    fps,
    get ready() { return ready; },
  };

  start();
})();

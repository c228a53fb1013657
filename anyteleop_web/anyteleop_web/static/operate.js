// The browser operator (/operate): the browser's camera -> MediaPipe Hands in this page -> frames over
// /ws/operate (anyteleop_web.browser_operator documents the message and what the server rejects).
'use strict';
(function () {
  const $ = (id) => document.getElementById(id);
  const now = () => performance.timeOrigin + performance.now();
  const BONES = [[0, 1], [1, 2], [2, 3], [3, 4], [0, 5], [5, 6], [6, 7], [7, 8], [5, 9], [9, 10], [10, 11],
    [11, 12], [9, 13], [13, 14], [14, 15], [15, 16], [13, 17], [0, 17], [17, 18], [18, 19], [19, 20]];
  // what tests and benchmarks read (page side of browser_fps, frames_lost)
  const state = window.operateState = {
    role: 'connecting', ready: false, processed: 0, detected: 0, sent: 0, dropped: 0, fps: 0,
    trackMs: [], error: '', startedMs: 0,
  };
  let ws = null;
  let seq = 0;
  const canvas = $('canvas');
  const ctx = canvas.getContext('2d');
  const video = $('video');

  function fail(text) {
    state.error = text;
    $('message').textContent = text;
    $('message').className = 'error';
  }

  function setRole(msg) {
    state.role = msg.role;
    $('role').textContent = msg.role === 'driver' ? 'driving' : 'watching: ' + msg.message;
    $('role').className = msg.role;
    $('drive').hidden = msg.role === 'driver';
  }

  function connect() {
    ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws/operate');
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { return; }
      if (msg.type === 'ping') {
        ws.send(JSON.stringify({type: 'pong', id: msg.id, browser_ms: now()}));
      } else if (msg.type === 'role') {
        setRole(msg);
      }
    };
    ws.onclose = () => {
      state.role = 'disconnected';
      $('role').textContent = 'disconnected from the viewer';
      $('role').className = 'error';
    };
  }
  $('drive').onclick = () => { if (ws && ws.readyState === 1) ws.send(JSON.stringify({type: 'claim'})); };

  function draw(image, res, w, h) {
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    ctx.drawImage(image, 0, 0, w, h);
    for (const lms of res.multiHandLandmarks || []) {
      ctx.strokeStyle = '#0f0';
      ctx.lineWidth = 3;
      ctx.beginPath();
      for (const [a, b] of BONES) {
        ctx.moveTo(lms[a].x * w, lms[a].y * h);
        ctx.lineTo(lms[b].x * w, lms[b].y * h);
      }
      ctx.stroke();
      ctx.fillStyle = '#f33';
      for (const p of lms) { ctx.beginPath(); ctx.arc(p.x * w, p.y * h, 4, 0, 2 * Math.PI); ctx.fill(); }
    }
  }

  let pending = null;
  let fpsCount = 0;
  let fpsT = 0;

  function onResults(res) {
    const p = pending;
    if (!p) return;
    state.trackMs.push(performance.now() - p.t0);
    if (state.trackMs.length > 600) state.trackMs.shift();
    state.processed++;
    fpsCount++;
    const t = performance.now();
    if (t - fpsT >= 1000) { state.fps = fpsCount * 1000 / (t - fpsT); fpsCount = 0; fpsT = t; }
    draw(res.image, res, p.w, p.h);
    const hands = [];
    const lm = res.multiHandLandmarks || [];
    for (let i = 0; i < lm.length; i++) {
      const world = (res.multiHandWorldLandmarks || [])[i];
      const cls = (res.multiHandedness || [])[i];
      if (!world || !cls) continue;
      hands.push({landmarks: lm[i].flatMap((q) => [q.x, q.y, q.z]), world: world.flatMap((q) => [q.x, q.y, q.z]),
        label: cls.label, score: cls.score});
    }
    if (hands.length) state.detected++;
    $('fps').textContent = state.fps.toFixed(1) + ' fps';
    $('hands').textContent = hands.map((h) => h.label + ' ' + h.score.toFixed(2)).join(', ') || 'no hand';
    if (state.role !== 'driver' || !ws || ws.readyState !== 1) return;
    if (ws.bufferedAmount > 65536) { state.dropped++; return; }       // the link is slower than the camera
    ws.send(JSON.stringify({type: 'frame', seq: ++seq, capture_ms: p.capture, width: p.w, height: p.h, hands}));
    state.sent++;
  }

  async function pollServer() {
    try {
      const r = await fetch('/api/operate');
      if (r.ok) {
        const s = await r.json();
        state.server = s;
        const rej = Object.values(s.rejected || {}).reduce((a, b) => a + b, 0);
        $('server').textContent = 'server: ' + s.accepted + ' accepted, ' + rej + ' rejected' +
          (s.latency_ms_median != null ? ', ' + s.latency_ms_median.toFixed(0) + ' ms capture->published' : '');
      }
    } catch (e) { /* the viewer went away: the socket's close says so */ }
  }

  async function main() {
    let cfg;
    try {
      cfg = await (await fetch('/api/operate')).json();
    } catch (e) { fail('cannot read /api/operate: ' + e); return; }
    if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
      fail('no camera access here: open the page from localhost / 127.0.0.1 (e.g. through an ' +
        'SSH tunnel) or over https'); return;
    }
    if (typeof Hands === 'undefined') { fail('MediaPipe Hands is not installed on the viewer (scripts/setup.sh)'); return; }
    let stream;
    try {
      stream = await navigator.mediaDevices.getUserMedia(
        {video: {width: {ideal: cfg.width}, height: {ideal: cfg.height}}, audio: false});
    } catch (e) { fail('camera refused: ' + e); return; }
    video.srcObject = stream;
    await video.play();
    const hands = new Hands({locateFile: (f) => '/assets/vendor/mediapipe_hands/' + f});
    hands.setOptions({maxNumHands: cfg.max_num_hands, modelComplexity: cfg.model === 'lite' ? 0 : 1,
      minDetectionConfidence: 0.5, minTrackingConfidence: 0.5, selfieMode: false,
      useCpuInference: cfg.cpu_inference !== false});
    hands.onResults(onResults);
    await hands.initialize();
    connect();
    state.ready = true;
    state.startedMs = now();
    fpsT = performance.now();
    setInterval(pollServer, 1000);
    let busy = false;
    const useVfc = 'requestVideoFrameCallback' in HTMLVideoElement.prototype;
    const next = () => (useVfc ? video.requestVideoFrameCallback(onFrame) : requestAnimationFrame(() => onFrame()));
    async function onFrame(_ts, meta) {
      if (state.role !== 'driver' && video.readyState >= 2) {
        // a watching page shows its camera and tracks nothing (no CPU spent for frames nobody takes)
        const w = video.videoWidth;
        const h = video.videoHeight;
        if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
        ctx.drawImage(video, 0, 0, w, h);
      } else if (!busy && video.readyState >= 2) {
        busy = true;
        let capture = now();
        // the camera's capture time where the browser gives it (same time base as performance.now())
        if (meta && meta.captureTime && Math.abs(performance.timeOrigin + meta.captureTime - capture) < 1000) {
          capture = performance.timeOrigin + meta.captureTime;
        }
        pending = {capture, t0: performance.now(), w: video.videoWidth, h: video.videoHeight};
        try {
          await hands.send({image: video});
        } catch (e) { fail('hand tracking failed: ' + e); }
        busy = false;
      }
      next();
    }
    next();
  }
  main();
})();

// The 3D view: meshcat's viewer (served from the installed meshcat package) fed by /ws.
// Binary frames are meshcat set_object commands (msgpack, decoded by meshcat);
// text frames are JSON batches of meshcat commands (deletes, properties, transforms).
// window.anyteleop exposes the client state to tests and to the status panel.
(function () {
  'use strict';
  const state = {
    connected: false, client: null, seq: 0, batches: 0, objects: 0, resets: 0, errors: 0,
    lastBatchMs: 0, latencies: [], rendered: 0, renderedSeq: 0, frames: 0, config: null,
  };
  window.anyteleop = state;
  const pane = document.getElementById('meshcat-pane');
  if (!pane || typeof MeshCat === 'undefined') { return; }
  const viewer = new MeshCat.Viewer(pane);
  state.viewer = viewer;
  const pendingLatency = [];   // latencies measured since the last report to the server
  let lastFrameTime = -1;      // frames drawn with new scene state: state.frames

  // Pose of a scene path as 16 numbers (column-major, world frame z up), or null if absent.
  // Walks the tree without creating nodes (SceneNode.find would create them).
  state.worldMatrix = function (path) {
    let node = viewer.scene_tree;
    for (const name of path.split('/').filter(s => s.length > 0)) {
      node = node.children[name];
      if (node === undefined) { return null; }
    }
    // three.js is y-up: meshcat turns its scene root by Rx(-90 deg); report the pose in
    // meshcat's (z-up, ROS world) frame, i.e. relative to the scene root
    viewer.scene.updateMatrixWorld(true);
    const rel = new MeshCat.THREE.Matrix4().copy(viewer.scene.matrixWorld).invert()
      .multiply(node.object.matrixWorld);
    return Array.from(rel.elements);
  };
  state.hasObject = function (path) {
    let node = viewer.scene_tree;
    for (const name of path.split('/').filter(s => s.length > 0).concat(['<object>'])) {
      node = node.children[name];
      if (node === undefined) { return false; }
    }
    return node.object.type !== 'Group';
  };
  // Screen-space bounding box (CSS px) of everything under a path, or null.
  state.screenBox = function (path) {
    let node = viewer.scene_tree;
    for (const name of path.split('/').filter(s => s.length > 0)) {
      node = node.children[name];
      if (node === undefined) { return null; }
    }
    const box = new MeshCat.THREE.Box3().setFromObject(node.object);
    if (box.isEmpty()) { return null; }
    const rect = viewer.renderer.domElement.getBoundingClientRect();
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (let i = 0; i < 8; i++) {
      const v = new MeshCat.THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y,
        i & 4 ? box.max.z : box.min.z).project(viewer.camera);
      const sx = rect.left + (v.x + 1) / 2 * rect.width, sy = rect.top + (1 - v.y) / 2 * rect.height;
      x0 = Math.min(x0, sx); y0 = Math.min(y0, sy); x1 = Math.max(x1, sx); y1 = Math.max(y1, sy);
    }
    return { x0: Math.max(x0, rect.left), y0: Math.max(y0, rect.top),
             x1: Math.min(x1, rect.right), y1: Math.min(y1, rect.bottom) };
  };
  state.setVisible = function (path, visible) {   // local to this browser (tests: background reference)
    viewer.scene_tree.find(path.split('/').filter(s => s.length > 0)).object.visible = visible;
    viewer.set_dirty();
  };

  function applyCamera(cam) {
    if (!cam || !cam.position) { return; }
    const p = cam.position, t = cam.target || [0, 0, 0];
    // meshcat's camera hangs under /Cameras/default/rotated (Rx(+90 deg), three.js y-up):
    // a world point (x, y, z) is (x, z, -y) there.
    viewer.set_property(['Cameras', 'default', 'rotated', '<object>'], 'position', [p[0], p[2], -p[1]]);
    if (viewer.controls) { viewer.controls.target.set(t[0], t[2], -t[1]); viewer.controls.update(); }
    viewer.set_dirty();
  }

  fetch('/api/config').then(r => r.json()).then(cfg => {
    state.config = cfg;
    applyCamera(cfg.camera);
    if (cfg.hide_axes) { viewer.set_property(['Axes'], 'visible', false); }
  }).catch(e => console.warn('no viewer config', e));

  // A full scene (after a reset batch) is applied in one go when its closing batch arrives:
  // applied object by object, the browser would render the growing scene between
  // messages, which costs seconds with software WebGL.
  let snapshot = null;
  function applyObject(data) {
    try { viewer.handle_command_bytearray(new Uint8Array(data)); state.objects += 1; } catch (e) {
      state.errors += 1; console.warn('bad object', e);
    }
  }
  function handleBatch(msg) {
    if (msg.reset) {
      viewer.handle_command({ type: 'delete', path: '/meshcat' });
      state.resets += 1;
      snapshot = [];
    }
    if (snapshot !== null && msg.stamps !== undefined) {
      for (const data of snapshot) { applyObject(data); }
      snapshot = null;
    }
    for (const cmd of msg.cmds) {
      try { viewer.handle_command(cmd); } catch (e) { state.errors += 1; console.warn('bad command', cmd, e); }
    }
    if (msg.seq !== undefined && !msg.reset) { state.seq = msg.seq; }
    if (msg.stamps === undefined) { return; }
    state.batches += 1;
    state.lastBatchMs = Date.now();
    const seq = msg.seq;
    const stamps = Object.values(msg.stamps);
    const ws = state.ws;
    const ack = () => { if (ws.readyState === WebSocket.OPEN) { ws.send('{"type":"ack"}'); } };
    if (document.hidden) { ack(); }      // no frames in a hidden tab: acknowledge on receipt
    // meshcat renders in its requestAnimationFrame loop (registered before this one):
    // the update is on screen when this callback runs; acknowledging it then paces the
    // server to what this browser can draw.
    requestAnimationFrame((frameTime) => {
      if (!document.hidden) { ack(); }
      const now = Date.now();
      if (frameTime !== lastFrameTime) { state.frames += 1; lastFrameTime = frameTime; }
      for (const s of stamps) {
        const l = now - s;
        state.latencies.push(l); pendingLatency.push(l);
      }
      if (state.latencies.length > 2000) { state.latencies.splice(0, state.latencies.length - 2000); }
      state.rendered += 1;
      state.renderedSeq = Math.max(state.renderedSeq, seq);
    });
  }

  let backoff = 500;
  function connect() {
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const ws = new WebSocket(`${proto}//${location.host}/ws`);
    ws.binaryType = 'arraybuffer';
    state.ws = ws;
    ws.onopen = () => { state.connected = true; backoff = 500; ws.send('{"type":"flow"}'); };
    ws.onmessage = (ev) => {
      if (typeof ev.data === 'string') {
        let msg;
        try { msg = JSON.parse(ev.data); } catch (e) { state.errors += 1; return; }
        if (msg.type === 'hello') { state.client = msg.client; return; }
        if (msg.type === 'batch') { handleBatch(msg); }
      } else if (snapshot !== null) {
        snapshot.push(ev.data);
      } else {
        applyObject(ev.data);
      }
    };
    ws.onclose = () => {
      state.connected = false;
      snapshot = null;
      setTimeout(connect, backoff);          // the server resends the full scene on reconnect
      backoff = Math.min(backoff * 2, 5000);
    };
  }
  connect();

  setInterval(() => {
    if (state.ws && state.ws.readyState === WebSocket.OPEN && pendingLatency.length) {
      state.ws.send(JSON.stringify({ type: 'client_stats', latency_ms: pendingLatency.splice(0, 1000) }));
    }
  }, 1000);
})();

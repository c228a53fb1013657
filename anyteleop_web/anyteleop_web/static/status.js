// The status panel: per operator the camera preview (MJPEG), tracking state, calibration
// progress; robots; every module's rate and latency from /diagnostics with a small plot;
// episode buttons. Polls /api/status. All text goes in through textContent (names come
// from the network).
(function () {
  'use strict';
  const panel = document.getElementById('panel');
  if (!panel) { return; }
  const m = location.pathname.match(/^\/operator\/([A-Za-z0-9_]+(?:\/[A-Za-z0-9_]+)*)/);   // operator0, operator0/left
  const onlyOperator = m ? m[1] : null;
  const ui = { operators: {}, previews: {}, status: null, polls: 0, failures: 0 };
  window.anyteleopStatus = ui;

  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === 'class') { e.className = v; } else if (k === 'text') { e.textContent = v; } else { e.setAttribute(k, v); }
    }
    for (const c of children) { if (c !== null && c !== undefined) { e.appendChild(c); } }
    return e;
  }
  function fmt(v, digits) {
    if (v === null || v === undefined) { return '–'; }
    if (typeof v === 'number') { return v.toFixed(digits === undefined ? 1 : digits); }
    return String(v);
  }
  function clear(e) { while (e.firstChild) { e.removeChild(e.firstChild); } }

  // ---- static skeleton
  const title = el('h1', { text: onlyOperator ? `AnyTeleop · ${onlyOperator}` : 'AnyTeleop' });
  const viewerLine = el('div', { class: 'muted', id: 'viewer-line' });
  const episodeBox = el('section', { id: 'episode' });
  const opsBox = el('section', { id: 'operators' });
  const robotsBox = el('section', { id: 'robots' });
  const plot = el('canvas', { id: 'latency-plot', width: '400', height: '150' });
  const legend = el('div', { id: 'latency-legend', class: 'legend' });
  const modulesBox = el('section', { id: 'modules' });
  panel.append(title, viewerLine, episodeBox, opsBox, robotsBox,
    el('h2', { text: 'Latency (input age, else processing time), ms, last 60 s' }), plot, legend, modulesBox);

  // ---- episode buttons
  const episodeMsg = el('div', { class: 'muted', id: 'episode-msg' });
  const taskLine = el('div', { id: 'task-line' });
  const buttons = el('div', { class: 'buttons' });
  for (const action of ['start', 'stop', 'reset']) {
    const b = el('button', { id: `episode-${action}`, text: action === 'reset' ? 'Reset scene' : `${action[0].toUpperCase()}${action.slice(1)} episode` });
    b.addEventListener('click', () => {
      b.disabled = true;
      episodeMsg.textContent = `${action}…`;
      fetch(`/api/episode/${action}`, { method: 'POST', headers: { 'X-Anyteleop-Action': '1' } })
        .then(r => r.json()).then(j => { episodeMsg.textContent = j.message || (j.ok ? 'ok' : 'failed'); })
        .catch(e => { episodeMsg.textContent = `request failed: ${e}`; })
        .finally(() => { b.disabled = false; });
    });
    buttons.appendChild(b);
  }
  episodeBox.append(el('h2', { text: 'Episode' }), taskLine, buttons, episodeMsg);

  // ---- operators
  function operatorCard(name) {
    const card = el('div', { class: 'card operator', id: `operator-${name}` });
    const head = el('h2', {}, el('a', { href: `/operator/${name}`, text: name }));
    const badge = el('span', { class: 'badge', id: `tracking-${name}` });
    head.appendChild(badge);
    const info = el('div', { class: 'info', id: `info-${name}` });
    const calib = el('div', { class: 'calib' });
    const bar = el('div', { class: 'bar' }, el('div', { class: 'fill', id: `calib-fill-${name}` }));
    const calibText = el('span', { id: `calib-${name}` });
    calib.append(el('span', { text: 'calibration ' }), calibText, bar);
    const cams = el('div', { class: 'cams', id: `cams-${name}` });
    card.append(head, info, calib, cams);
    opsBox.appendChild(card);
    return { card, badge, info, calibText, fill: bar.firstChild, cams, camImgs: {} };
  }
  function updateOperator(o) {
    let u = ui.operators[o.operator];
    if (!u) { u = ui.operators[o.operator] = operatorCard(o.operator); }
    u.badge.textContent = o.tracking;
    u.badge.className = `badge state-${o.tracking}`;
    u.info.textContent = `hand ${o.handedness || '–'} · camera ${o.camera_id || '–'} · confidence ${fmt(o.confidence, 2)} · ${fmt(o.hand_rate_hz)} Hz`;
    u.calibText.textContent = `${o.calibration} ${Math.round(100 * o.calibration_progress)} % (residual ${fmt(o.calibration_residual_deg, 2)}°)`;
    u.fill.style.width = `${Math.round(100 * o.calibration_progress)}%`;
    for (const cam of o.cameras) {
      if (u.camImgs[cam]) { continue; }
      const img = el('img', { class: 'preview', id: `preview-${o.operator}-${cam}`, alt: `${o.operator}/${cam}`,
        src: `/preview/${o.operator}/${cam}.mjpg` });
      const fig = el('figure', {}, img, el('figcaption', { text: cam }));
      u.cams.appendChild(fig);
      u.camImgs[cam] = img;
      ui.previews[`${o.operator}/${cam}`] = img;
    }
  }

  // ---- robots
  function updateRobots(robots) {
    clear(robotsBox);
    robotsBox.appendChild(el('h2', { text: 'Robots' }));
    const t = el('table', { class: 'robots' });
    t.appendChild(el('tr', {}, ...['robot', 'config', 'joint states Hz', 'age s', 'unknown joints'].map(h => el('th', { text: h }))));
    for (const r of robots) {
      const tr = el('tr', { class: r.stale ? 'stale' : '', id: `robot-${r.robot}` });
      for (const v of [r.robot, r.config, fmt(r.joint_states_hz), fmt(r.age_s), r.unknown_joints.join(', ') || '–']) {
        tr.appendChild(el('td', { text: v }));
      }
      t.appendChild(tr);
    }
    robotsBox.appendChild(t);
  }

  // ---- modules
  function moduleOrder(mods) {
    if (!onlyOperator) { return mods; }
    const mine = mods.filter(x => x.name.startsWith(`/${onlyOperator}/`));
    return mine.concat(mods.filter(x => !x.name.startsWith(`/${onlyOperator}/`)));
  }
  function updateModules(mods) {
    clear(modulesBox);
    modulesBox.appendChild(el('h2', { text: 'Modules (/diagnostics)' }));
    const t = el('table', { class: 'modules', id: 'modules-table' });
    t.appendChild(el('tr', {}, ...['node', 'module', 'state', 'Hz', 'proc ms p50/p99', 'age ms p50/p99', 'rej.']
      .map(h => el('th', { text: h }))));
    for (const x of moduleOrder(mods)) {
      const v = x.values;
      const tr = el('tr', { class: `level-${x.level}` });
      tr.dataset.node = x.name;
      const cells = [x.name, x.module, x.level, fmt(v.rate_hz), `${fmt(v.proc_ms_median, 2)} / ${fmt(v.proc_ms_p99, 2)}`,
        `${fmt(v.input_age_ms_median)} / ${fmt(v.input_age_ms_p99)}`, fmt(v.rejected_total, 0)];
      cells.forEach((c, i) => {
        const td = el('td', { text: c });
        if (i === 3) { td.className = 'rate'; }
        tr.appendChild(td);
      });
      if (Object.keys(x.rejected).length) {
        tr.title = Object.entries(x.rejected).map(([k, n]) => `${k}: ${n}`).join('\n');
      }
      t.appendChild(tr);
    }
    modulesBox.appendChild(t);
  }

  // ---- latency plot (plain canvas, no library)
  const COLORS = ['#e6194b', '#3cb44b', '#4363d8', '#f58231', '#911eb4', '#42d4f4', '#f032e6', '#bfef45', '#469990', '#9a6324'];
  function drawPlot(mods) {
    const ctx = plot.getContext('2d');
    const W = plot.width, H = plot.height, L = 38, B = 18, span = 60;
    ctx.clearRect(0, 0, W, H);
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
    const series = moduleOrder(mods).filter(x => x.history.length > 1).slice(0, COLORS.length);
    let ymax = 1;
    for (const s of series) { for (const [t, v] of s.history) { if (t >= -span) { ymax = Math.max(ymax, v); } } }
    ymax *= 1.15;
    ctx.strokeStyle = '#ccc'; ctx.fillStyle = '#555'; ctx.font = '10px sans-serif'; ctx.lineWidth = 1;
    for (let i = 0; i <= 4; i++) {
      const y = H - B - (H - B - 6) * i / 4;
      ctx.beginPath(); ctx.moveTo(L, y); ctx.lineTo(W - 4, y); ctx.stroke();
      ctx.fillText((ymax * i / 4).toFixed(ymax < 10 ? 1 : 0), 2, y + 3);
    }
    for (const t of [-60, -45, -30, -15, 0]) {
      const x = L + (W - L - 4) * (t + span) / span;
      ctx.fillText(`${t}s`, x - 10, H - 4);
    }
    clear(legend);
    series.forEach((s, i) => {
      ctx.strokeStyle = COLORS[i]; ctx.lineWidth = 1.5; ctx.beginPath();
      let first = true;
      for (const [t, v] of s.history) {
        if (t < -span) { continue; }
        const x = L + (W - L - 4) * (t + span) / span, y = H - B - (H - B - 6) * v / ymax;
        if (first) { ctx.moveTo(x, y); first = false; } else { ctx.lineTo(x, y); }
      }
      ctx.stroke();
      const item = el('span', { class: 'item' });
      const sw = el('span', { class: 'swatch' }); sw.style.background = COLORS[i];
      item.append(sw, document.createTextNode(`${s.name} (${s.latency_key === 'input_age_ms_median' ? 'age' : 'proc'})`));
      legend.appendChild(item);
    });
  }

  function render(st) {
    ui.status = st;
    const v = st.viewer || {};
    const mine = window.anyteleop && window.anyteleop.latencies ? window.anyteleop.latencies.slice(-100) : [];
    const med = mine.length ? mine.slice().sort((a, b) => a - b)[Math.floor(mine.length / 2)] : null;
    viewerLine.textContent = `${v.clients || 0} browser(s) · scene updates ${fmt(v.batch_rate_hz)} Hz · ` +
      `browser latency p50 ${fmt(v.browser_latency_ms_median)} ms (this window ${fmt(med)} ms)`;
    const task = st.task;
    taskLine.textContent = task ? `task ${task.task} · episode ${task.episode} · ${task.state} · progress ${Math.round(100 * task.progress)} % · ${task.detail}` : 'no task state (/scene/task_state)';
    const services = st.services || {};
    for (const action of ['start', 'stop', 'reset']) {
      const b = document.getElementById(`episode-${action}`);
      const avail = services[action];
      b.title = avail ? '' : 'service not available';
      b.classList.toggle('unavailable', !avail);
    }
    for (const o of (st.operators || [])) {
      if (!onlyOperator || o.operator === onlyOperator) { updateOperator(o); }
    }
    updateRobots(st.robots || []);
    updateModules(st.modules || []);
    drawPlot(st.modules || []);
  }

  function poll() {
    fetch('/api/status').then(r => r.json()).then(st => { ui.polls += 1; render(st); })
      .catch(() => { ui.failures += 1; viewerLine.textContent = 'viewer not reachable'; })
      .finally(() => setTimeout(poll, 500));
  }
  poll();
})();

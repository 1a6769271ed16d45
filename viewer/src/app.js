// amppi replay viewer: draws one logged run (the AM, the door or the valve, the floor, the
// reference as a ghost, the hook and disturbance forces) from the JSON that scripts/replay.py
// embeds in the page, with play, pause, speed, a time slider, orbit and zoom. Inlined into the
// page after the three.js bundle (global THREE); see docs/viewer.md.
//
// URL fragment (or query): t=<s> starts at that time; snapshot=1 poses the page for a
// screenshot (fixed camera, no controls, a caption; hud=0 drops the caption; size=W,H draws
// W x H CSS px whatever the window, so that a screenshot and the report agree); ghost=0
// hides the reference; speed=<x>; play=1 starts playing.
(function () {
  'use strict';
  const report = window.amppiReport;
  const fail = window.amppiFail;
  const started = performance.now();  // navigation start to here: loading and parsing
  // Bounds of what the page draws, as in scripts/replay.py.
  const MAX_LENGTH = 100;     // m
  const MAX_POSITION = 1000;  // m
  const MAX_SPOKES = 64;

  // ---- the data ----
  let data;
  try {
    data = JSON.parse(document.getElementById('amppi-data').textContent);
  } catch (e) {
    fail('the embedded log is not valid JSON: ' + e.message);
    return;
  }
  if (data && Array.isArray(data.errors) && data.errors.length > 0) {
    data.errors.forEach(fail);
    return;
  }
  const problems = validate(data);
  if (problems.length > 0) {
    problems.forEach(fail);
    return;
  }
  if (typeof THREE === 'undefined' || !THREE.WebGLRenderer) {
    fail('three.js is missing from the page (viewer/dist/three-bundle.js was not inlined)');
    return;
  }

  /** The problems with the embedded data, as messages that name the column or key. */
  function validate(d) {
    const out = [];
    if (!d || typeof d !== 'object') return ['the embedded log is empty'];
    const c = d.columns;
    if (!c || typeof c !== 'object') return ['the embedded log has no columns'];
    const required = ['time', 'x', 'y', 'z', 'roll', 'pitch', 'yaw', 'object_angle',
                      'hook_force'];
    const n = Array.isArray(c.time) ? c.time.length : 0;
    for (const name of required) {
      if (!Array.isArray(c[name])) {
        out.push('the log has no column "' + name + '"');
      } else if (c[name].length !== n) {
        out.push('column "' + name + '" has ' + c[name].length + ' values, "time" has ' + n);
      } else {
        const bad = c[name].findIndex((v) => typeof v !== 'number' || !isFinite(v));
        if (bad >= 0) out.push('column "' + name + '", row ' + (bad + 1) + ': not a number');
      }
    }
    if (n === 0 && out.length === 0) out.push('the log has no rows');
    if (!Array.isArray(d.mode) || d.mode.length !== n) {
      out.push('the log has no column "mode" (approach, interaction, retreat or done per row)');
    }
    const g = d.geometry;
    if (!g || (g.object !== 'door' && g.object !== 'valve')) {
      out.push('the metadata names no object ("object": "door" or "valve")');
      return out;
    }
    // What replay.py checks too (a page can be edited by hand): a geometry the scene can be
    // built from in bounded time and memory, and that the examples would accept.
    const show = (v) => String(JSON.stringify(v)).slice(0, 60);
    const number = (v) => typeof v === 'number' && isFinite(v);
    const check = (obj, key, prefix, ok, what) => {
      if (!ok(obj[key])) {
        out.push('the metadata key "' + prefix + key + '" is ' + show(obj[key]) + ', not ' +
                 what);
        return false;
      }
      return true;
    };
    const length = (v) => number(v) && v > 0 && v <= MAX_LENGTH;
    const offset = (v) => number(v) && v >= 0 && v <= MAX_LENGTH;
    const point = (v) => Array.isArray(v) && v.length === 3 &&
      v.every((x) => number(x) && Math.abs(x) <= MAX_POSITION);
    const lengthText = 'a length in (0, ' + MAX_LENGTH + '] m';
    const lengths = (obj, keys, prefix) =>
      keys.map((k) => check(obj, k, prefix, length, lengthText)).every(Boolean);
    check(g, 'heading', '', number, 'a number');
    if (g.object === 'door') {
      check(g, 'hinge', '', point, '[x, y, z] within ' + MAX_POSITION + ' m');
      lengths(g, ['width', 'height', 'thickness'], '');
      const h = g.handle;
      if (!h || typeof h !== 'object') {
        out.push('the metadata has no "handle"');
      } else {
        lengths(h, ['length', 'standoff', 'radius', 'leg_radius', 'edge_offset'], 'handle.');
        check(h, 'leg_inset', 'handle.', offset, 'a length in [0, ' + MAX_LENGTH + '] m');
        check(h, 'height', 'handle.', offset, 'a length in [0, ' + MAX_LENGTH + '] m');
      }
    } else {
      check(g, 'centre', '', point, '[x, y, z] within ' + MAX_POSITION + ' m');
      lengths(g, ['radius', 'rim_section_radius', 'spoke_radius', 'hub_radius', 'hub_height'],
              '');
      check(g, 'spokes', '', (v) => Number.isInteger(v) && v >= 1 && v <= MAX_SPOKES,
            'a whole number from 1 to ' + MAX_SPOKES);
    }
    if (!g.am || typeof g.am !== 'object') {
      out.push('the metadata has no "am"');
    } else if (lengths(g.am, ['body_radius', 'body_height', 'rod_length', 'hook_length',
                              'rod_radius'], 'am.') &&
               !(g.am.rod_length > g.am.body_radius + 2 * g.am.rod_radius)) {
      out.push('the metadata key "am.rod_length" is ' + g.am.rod_length + ', not greater ' +
               'than am.body_radius + 2 am.rod_radius');
    }
    return out;
  }

  const col = data.columns;
  const g = data.geometry;
  const am = g.am;
  const n = col.time.length;
  const has = (name) => Array.isArray(col[name]) && col[name].length === n;
  const hasRef = ['ref_x', 'ref_y', 'ref_z', 'ref_roll', 'ref_pitch', 'ref_yaw'].every(has);
  const hasEE = ['ee_x', 'ee_y', 'ee_z'].every(has);
  const hasHookVec = ['hook_fx', 'hook_fy', 'hook_fz'].every(has);
  const hasDist = ['disturbance_fx', 'disturbance_fy', 'disturbance_fz'].every(has);
  const costNames = Object.keys(col).filter((k) => k.startsWith('cost_'));
  const t0 = col.time[0];
  const t1 = col.time[n - 1];

  // ---- the URL's options ----
  const params = new URLSearchParams(
    (location.search.replace(/^\?/, '') + '&' + location.hash.replace(/^#/, '')));
  const snapshot = params.get('snapshot') === '1';
  const startTime = params.has('t') ? Number(params.get('t')) : t0;
  if (!isFinite(startTime)) {
    fail('the URL\'s t=' + params.get('t') + ' is not a time');
    return;
  }
  if (snapshot) document.body.classList.add('snapshot');
  // The drawing's size: the window's, or size=W,H.
  let width = window.innerWidth;
  let height = window.innerHeight;
  if (params.has('size')) {
    const wh = params.get('size').split(',').map(Number);
    if (wh.length !== 2 || !wh.every((v) => v >= 16 && v <= 8192)) {
      fail('the URL\'s size=' + params.get('size') + ' is not W,H in pixels');
      return;
    }
    [width, height] = wh;
  }
  if (params.get('hud') === '0') document.body.classList.add('nohud');
  if (params.get('ghost') === '0') document.getElementById('ghost').checked = false;

  let dirty = true;  // the scene needs rendering

  // ---- the scene (z up, metres, world frame of the log) ----
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: snapshot });
  } catch (e) {
    fail('WebGL is not available in this browser: ' + e.message);
    return;
  }
  const view = document.getElementById('view');
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(width, height);
  renderer.shadowMap.enabled = true;
  renderer.shadowMap.type = THREE.PCFShadowMap;
  view.appendChild(renderer.domElement);

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xe8ecf0);
  scene.fog = new THREE.Fog(0xe8ecf0, 6, 25);
  const camera = new THREE.PerspectiveCamera(40, width / height,
                                             0.02, 200);
  camera.up.set(0, 0, 1);

  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f96, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.castShadow = true;
  sun.shadow.mapSize.set(1024, 1024);

  const mat = (color, extra) => new THREE.MeshPhongMaterial(
    Object.assign({ color: color, shininess: 30 }, extra || {}));
  const mesh = (geometry, material, shadows) => {
    const m = new THREE.Mesh(geometry, material);
    if (shadows !== false) { m.castShadow = true; m.receiveShadow = true; }
    return m;
  };
  // three's cylinders and capsules run along y; these turn them onto z or x.
  const alongZ = (geometry) => geometry.rotateX(Math.PI / 2);
  const alongX = (geometry) => geometry.rotateZ(-Math.PI / 2);

  // The floor (z = 0), with a 0.25 m grid.
  const floor = new THREE.Mesh(new THREE.PlaneGeometry(200, 200),
                               new THREE.ShadowMaterial({ opacity: 0.25 }));
  floor.receiveShadow = true;
  scene.add(floor);
  const base = new THREE.Mesh(new THREE.PlaneGeometry(200, 200), mat(0xd5d9de));
  base.position.z = -0.001;
  scene.add(base);
  const grid = new THREE.GridHelper(20, 80, 0x9aa3ad, 0xb8bfc7);
  grid.rotateX(Math.PI / 2);
  grid.position.z = 0.0005;
  scene.add(grid);

  // ---- the AM (F_B: body cylinder on z_B, rod along +x_B, hook down at the rod's end) ----
  function makeAM(ghost) {
    const extra = ghost ? { transparent: true, opacity: 0.28, depthWrite: false } : {};
    const group = new THREE.Group();
    const shadows = !ghost;
    const body = mesh(alongZ(new THREE.CylinderGeometry(am.body_radius, am.body_radius,
                                                        am.body_height, 40)),
                      mat(ghost ? 0x3b82c4 : 0x4f6d8a, extra), shadows);
    group.add(body);
    // The front of the platform (towards the rod), so that the yaw reads at a glance.
    const nose = mesh(alongZ(new THREE.CylinderGeometry(0.25 * am.body_radius,
                                                        0.25 * am.body_radius,
                                                        am.body_height * 1.02, 20)),
                      mat(ghost ? 0x3b82c4 : 0xe0a030, extra), shadows);
    nose.position.x = 0.65 * am.body_radius;
    group.add(nose);
    const rodStart = am.body_radius;
    const rodLength = am.rod_length - rodStart;
    const rod = mesh(alongX(new THREE.CylinderGeometry(am.rod_radius, am.rod_radius,
                                                       rodLength, 12)),
                     mat(ghost ? 0x3b82c4 : 0x30343a, extra), shadows);
    rod.position.x = rodStart + 0.5 * rodLength;
    group.add(rod);
    const hook = mesh(alongZ(new THREE.CapsuleGeometry(am.rod_radius, am.hook_length, 4, 12)),
                      mat(ghost ? 0x3b82c4 : 0xc0392b, extra), shadows);
    hook.position.set(am.rod_length, 0, -0.5 * am.hook_length);
    group.add(hook);
    return group;
  }
  const amBody = makeAM(false);
  scene.add(amBody);
  const ghost = hasRef ? makeAM(true) : null;
  if (ghost) scene.add(ghost);

  // ---- the object ----
  const objectFrame = new THREE.Group();  // O (door) or V (valve): at the origin, at heading
  const leaf = new THREE.Group();          // the moving part, turned by the logged angle
  objectFrame.add(leaf);
  scene.add(objectFrame);
  let objectSign = 1;                      // +1: turns about +z_W, -1: about -z_W
  let panelMesh = null;
  const woodish = mat(0xb98a5a);
  const metal = mat(0x8c9399, { shininess: 80 });
  if (g.object === 'door') {
    const side = g.hinge_side === 'left' ? -1 : 1;
    objectSign = side;
    objectFrame.position.set(g.hinge[0], g.hinge[1], g.hinge[2]);
    objectFrame.rotation.z = g.heading;
    const panel = mesh(new THREE.BoxGeometry(g.width, g.thickness, g.height), woodish);
    panel.position.set(side * 0.5 * g.width, 0, 0.5 * g.height);
    leaf.add(panel);
    panelMesh = panel;
    const h = g.handle;
    const barX = side * (g.width - h.edge_offset);
    const barY = 0.5 * g.thickness + h.standoff;
    const bar = mesh(alongZ(new THREE.CylinderGeometry(h.radius, h.radius, h.length, 16)),
                     metal);
    bar.position.set(barX, barY, h.height);
    leaf.add(bar);
    const bottom = h.height - 0.5 * h.length;
    const top = h.height + 0.5 * h.length;
    for (const z of [bottom + h.leg_inset, top - h.leg_inset]) {
      const leg = mesh(new THREE.CapsuleGeometry(h.leg_radius, h.standoff, 4, 12), metal);
      leg.position.set(barX, 0.5 * g.thickness + 0.5 * h.standoff, z);
      leaf.add(leg);
    }
    // The hinge: a pin on the axis (fixed, not turning with the panel).
    const pin = mesh(alongZ(new THREE.CylinderGeometry(0.012, 0.012, g.height * 1.04, 12)),
                     mat(0x40454c));
    pin.position.z = 0.5 * g.height;
    objectFrame.add(pin);
    // A post from the floor to the hinge, so that the door does not float.
    if (g.hinge[2] > 0.01) {
      const post = mesh(new THREE.BoxGeometry(0.04, 0.04, g.hinge[2]), mat(0x9aa0a6));
      post.position.set(-side * 0.03, -0.03, -0.5 * g.hinge[2]);
      objectFrame.add(post);
    }
  } else {
    objectFrame.position.set(g.centre[0], g.centre[1], g.centre[2]);
    objectFrame.rotation.z = g.heading;
    const rim = mesh(new THREE.TorusGeometry(g.radius, g.rim_section_radius, 12, 64), metal);
    leaf.add(rim);
    const hub = mesh(alongZ(new THREE.CylinderGeometry(g.hub_radius, g.hub_radius,
                                                       g.hub_height, 24)), metal);
    leaf.add(hub);
    const spokeLength = g.radius - g.hub_radius;
    for (let i = 0; i < g.spokes; ++i) {
      const arm = new THREE.Group();
      arm.rotation.z = 2 * Math.PI * i / g.spokes;
      // Spoke 0 (along x_V at angle 0) in another colour, so that the turn reads.
      const spoke = mesh(alongX(new THREE.CylinderGeometry(g.spoke_radius, g.spoke_radius,
                                                           spokeLength, 12)),
                         i === 0 ? mat(0xc0392b) : metal);
      spoke.position.x = g.hub_radius + 0.5 * spokeLength;
      arm.add(spoke);
      leaf.add(arm);
    }
    // The stem under the hub (fixed).
    const stemHeight = g.centre[2] - 0.5 * g.hub_height;
    if (stemHeight > 0.01) {
      const stem = mesh(alongZ(new THREE.CylinderGeometry(0.015, 0.015, stemHeight, 12)),
                        mat(0x9aa0a6));
      stem.position.z = -0.5 * g.hub_height - 0.5 * stemHeight;
      objectFrame.add(stem);
    }
  }

  // ---- the force arrows (from the hook tip) ----
  let maxForce = 0;
  const norm3 = (a, b, c, i) => Math.hypot(col[a][i], col[b][i], col[c][i]);
  for (let i = 0; i < n; ++i) {
    if (hasHookVec) maxForce = Math.max(maxForce, norm3('hook_fx', 'hook_fy', 'hook_fz', i));
    if (hasDist) {
      maxForce = Math.max(maxForce,
                          norm3('disturbance_fx', 'disturbance_fy', 'disturbance_fz', i));
    }
  }
  // The largest force 0.3 m long (at most 10 cm per newton).
  const arrowScale = maxForce > 0 ? Math.min(0.1, 0.3 / maxForce) : 0.02;
  const hookArrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(),
                                          0.1, 0x2e7d32);
  const distArrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(),
                                          0.1, 0x8e24aa);
  for (const a of [hookArrow, distArrow]) {
    a.visible = false;
    a.line.material.linewidth = 2;
    scene.add(a);
  }
  const hookTip = new THREE.Mesh(new THREE.SphereGeometry(0.012, 12, 8),
                                 new THREE.MeshBasicMaterial({ color: 0x2e7d32 }));
  scene.add(hookTip);
  function setArrow(arrow, origin, f) {
    const length = f.length();
    if (!(length > 1e-6)) { arrow.visible = false; return; }
    arrow.visible = true;
    arrow.position.copy(origin);
    arrow.setDirection(f.clone().divideScalar(length));
    const l = Math.max(length * arrowScale, 0.02);
    arrow.setLength(l, Math.min(0.05, 0.3 * l), Math.min(0.025, 0.15 * l));
  }

  // ---- the fixed camera, aimed from the geometry ----
  const v3 = (x, y, z) => new THREE.Vector3(x, y, z);
  function fixedView() {
    if (g.object === 'door') {
      const side = g.hinge_side === 'left' ? -1 : 1;
      const xo = v3(Math.cos(g.heading), Math.sin(g.heading), 0);
      const yo = v3(-Math.sin(g.heading), Math.cos(g.heading), 0);
      const hinge = v3(g.hinge[0], g.hinge[1], g.hinge[2]);
      // Between the panel and where the AM works in front of it, at the handle's height.
      const target = hinge.clone().addScaledVector(xo, side * 0.45 * g.width)
        .addScaledVector(yo, 0.3 + 0.3 * am.rod_length).add(v3(0, 0, g.handle.height));
      // In front of the handle side, off to the hinge's side, so that the panel shows its
      // handle side at every angle from 0 to 90 deg (it never turns edge-on), and from 54 deg
      // above, so that the AM does not hide the hook and the bar.
      const dir = yo.clone().addScaledVector(xo, -side * 0.6).add(v3(0, 0, 1.6)).normalize();
      const dist = 0.6 + 1.4 * (am.rod_length + am.body_radius) + 1.2 * g.width;
      return fit(target, dir, dist);
    }
    const centre = v3(g.centre[0], g.centre[1], g.centre[2]);
    // From above, from the side of the line from the valve to the AM's start and a little
    // behind the valve, so that the body does not hide the hook on the rim.
    const start = v3(col.x[0], col.y[0], 0);
    const u = start.clone().sub(v3(centre.x, centre.y, 0));
    if (u.length() < 1e-6) u.set(Math.cos(g.heading), Math.sin(g.heading), 0);
    u.normalize();
    const side = v3(-u.y, u.x, 0);
    const target = centre.clone().addScaledVector(u, 0.45 * am.rod_length);
    const dir = side.clone().addScaledVector(u, -0.35).add(v3(0, 0, 1.1)).normalize();
    const dist = 0.8 + 1.5 * (am.rod_length + am.body_radius) + 2 * g.radius;
    return fit(target, dir, dist);
  }
  /** Along `dir`, at `dist` or farther back (up to 12 m), aimed at `target` moved halfway to
   *  the middle of the run's extent, so that the AM (its platform's rim and its hook tip,
   *  every few rows) and the object stay in view. */
  function fit(target, dir, dist) {
    const points = [];
    const step = Math.max(1, Math.floor(n / 400));
    const r = am.body_radius;
    const h = 0.5 * am.body_height;
    for (let i = 0; i < n; i += step) {
      for (const [dx, dy] of [[r, 0], [-r, 0], [0, r], [0, -r]]) {
        points.push(v3(col.x[i] + dx, col.y[i] + dy, col.z[i] + h));
        points.push(v3(col.x[i] + dx, col.y[i] + dy, col.z[i] - h));
      }
      if (hasEE) points.push(v3(col.ee_x[i], col.ee_y[i], col.ee_z[i]));
    }
    points.push(target.clone());
    const lo = points[0].clone();
    const hi = points[0].clone();
    for (const p of points) { lo.min(p); hi.max(p); }
    const aim = target.clone().lerp(lo.clone().add(hi).multiplyScalar(0.5), 0.5);
    const right = new THREE.Vector3().crossVectors(dir, v3(0, 0, 1)).normalize();
    const up = new THREE.Vector3().crossVectors(right, dir).normalize();
    const ty = 0.9 * Math.tan(camera.fov * Math.PI / 360);
    const tx = ty * camera.aspect;
    for (const p of points) {
      const q = p.clone().sub(aim);
      const along = q.dot(dir);
      dist = Math.max(dist, along + Math.abs(q.dot(right)) / tx, along + Math.abs(q.dot(up)) / ty);
    }
    dist = Math.min(dist, 12);
    return { target: aim, position: aim.clone().addScaledVector(dir, dist) };
  }
  const home = fixedView();
  camera.position.copy(home.position);
  camera.lookAt(home.target);
  sun.position.copy(home.target).add(v3(1.5, -1.0, 4.0));
  sun.target.position.copy(home.target);
  const s = 2.5;
  Object.assign(sun.shadow.camera, { left: -s, right: s, top: s, bottom: -s, near: 0.5,
                                     far: 12 });
  scene.add(sun);
  scene.add(sun.target);

  let controls = null;
  if (!snapshot) {
    controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.target.copy(home.target);
    controls.enableDamping = false;
    controls.update();
    controls.addEventListener('change', () => { dirty = true; });
  }

  // ---- the heads-up display ----
  const el = (id) => document.getElementById(id);
  const modeAt = (i) => data.mode[i];
  const deg = (r) => fmt(r * 180 / Math.PI, 1) + '\u00b0';
  el('title').textContent = (g.object === 'door' ? 'door' : 'valve') + ' \u2014 ' +
                            (data.source || 'log');
  const dec = data.decimation;
  el('geometry-note').textContent = (data.geometry_note || '') + (dec && dec.every > 1
    ? ' \u00b7 decimated: 1 row in ' + dec.every + ' of ' + dec.rows : '');
  if (dec && dec.every > 1) report.decimation = dec;
  if (Array.isArray(g.defaulted)) {
    el('geometry-note').title = 'the paper\'s values for: ' + g.defaulted.join(', ');
  }
  el('h-angle-label').textContent = g.object === 'door' ? 'door angle' : 'valve angle';
  const costRows = costNames.map((name) => {
    const tr = document.createElement('tr');
    const a = document.createElement('td');
    a.textContent = name.slice(5);
    const b = document.createElement('td');
    b.className = 'v';
    tr.appendChild(a);
    tr.appendChild(b);
    el('h-costs').appendChild(tr);
    return b;
  });
  const legend = [
    ['#4f6d8a', 'AM (body, rod, hook)'],
    hasRef ? ['rgba(59,130,196,0.4)', 'reference pose (ghost)'] : null,
    hasHookVec ? ['#2e7d32', 'hook force (' + (arrowScale * 100).toPrecision(2) + ' cm/N)']
               : ['#2e7d32', 'hook tip (force vector not logged)'],
    hasDist ? ['#8e24aa', 'disturbance (' + (arrowScale * 100).toPrecision(2) + ' cm/N)']
            : null,
  ].filter(Boolean);
  for (const [color, text] of legend) {
    const line = document.createElement('div');
    const sw = document.createElement('span');
    sw.className = 'sw';
    sw.style.background = color;
    line.appendChild(sw);
    line.appendChild(document.createTextNode(text));
    el('legend').appendChild(line);
  }
  const fmt = (v, digits) => {
    if (typeof v !== 'number' || !isFinite(v)) return '\u2014';
    const text = v.toFixed(digits);
    return /^-0\.?0*$/.test(text) ? text.slice(1) : text;  // no "-0.0"
  };
  const fmtCost = (v) => {
    if (typeof v !== 'number' || !isFinite(v)) return '\u2014';
    const a = Math.abs(v);
    return a !== 0 && (a >= 1e5 || a < 1e-3) ? v.toExponential(2) : v.toFixed(3);
  };

  // ---- posing the scene at time t ----
  /** The last row at or before t (binary search on the logged times). */
  function rowAt(t) {
    let lo = 0;
    let hi = n - 1;
    if (t <= col.time[0]) return 0;
    if (t >= col.time[hi]) return hi;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (col.time[mid] <= t) lo = mid; else hi = mid;
    }
    return lo;
  }
  const tip = new THREE.Vector3();
  function pose(t) {
    const i = rowAt(t);
    amBody.position.set(col.x[i], col.y[i], col.z[i]);
    amBody.rotation.set(col.roll[i], col.pitch[i], col.yaw[i], 'ZYX');  // Rz Ry Rx
    if (ghost) {
      ghost.position.set(col.ref_x[i], col.ref_y[i], col.ref_z[i]);
      ghost.rotation.set(col.ref_roll[i], col.ref_pitch[i], col.ref_yaw[i], 'ZYX');
      ghost.visible = el('ghost').checked;
    }
    const angle = col.object_angle[i];
    leaf.rotation.z = objectSign * angle;
    if (hasEE) {
      tip.set(col.ee_x[i], col.ee_y[i], col.ee_z[i]);
    } else {
      amBody.updateMatrixWorld();
      tip.set(am.rod_length, 0, -am.hook_length).applyMatrix4(amBody.matrixWorld);
    }
    hookTip.position.copy(tip);
    if (hasHookVec) setArrow(hookArrow, tip, v3(col.hook_fx[i], col.hook_fy[i], col.hook_fz[i]));
    if (hasDist) {
      setArrow(distArrow, tip,
               v3(col.disturbance_fx[i], col.disturbance_fy[i], col.disturbance_fz[i]));
    }
    const contact = has('hook_contact') && col.hook_contact[i] > 0.5;
    el('h-mode').textContent = modeAt(i);
    el('h-time').textContent = fmt(col.time[i], 2) + ' s / ' + fmt(t1, 2) + ' s';
    el('h-angle').textContent = fmt(angle, 3) + ' rad (' + deg(angle) + ')';
    el('h-angle-ref').textContent = has('object_reference')
      ? fmt(col.object_reference[i], 3) + ' rad' : 'not logged';
    el('h-force').textContent = fmt(col.hook_force[i], 2) + ' N' + (contact ? ' (contact)' : '');
    let disturbance = has('disturbed') && col.disturbed[i] > 0.5 ? 'on' : 'off';
    if (hasDist) {
      disturbance += ', ' + fmt(norm3('disturbance_fx', 'disturbance_fy', 'disturbance_fz', i),
                                2) + ' N';
    }
    el('h-disturbance').textContent = disturbance;
    costNames.forEach((name, k) => { costRows[k].textContent = fmtCost(col[name][i]); });
    el('caption').textContent = 't = ' + fmt(col.time[i], 2) + ' s \u00b7 ' + modeAt(i) +
      ' \u00b7 ' + (g.object === 'door' ? 'door ' : 'valve ') + deg(angle) +
      ' \u00b7 hook ' + fmt(col.hook_force[i], 1) + ' N';
    el('clock').textContent = fmt(t, 2) + ' / ' + fmt(t1, 2) + ' s';
    return i;
  }

  // ---- playback ----
  const slider = el('slider');
  slider.min = String(t0);
  slider.max = String(t1);
  let time = Math.min(Math.max(startTime, t0), t1);
  let playing = params.get('play') === '1' && !snapshot;
  let speed = params.has('speed') ? Number(params.get('speed')) || 1 : 1;
  let last = null;
  const playButton = el('play');
  const speedSelect = el('speed');
  if ([...speedSelect.options].some((o) => Number(o.value) === speed)) {
    speedSelect.value = String([...speedSelect.options].find((o) => Number(o.value) === speed)
      .value);
  }
  const setPlaying = (p) => {
    playing = p;
    if (playing && time >= t1) time = t0;
    playButton.textContent = playing ? 'pause' : 'play';
    last = null;
    dirty = true;
  };
  setPlaying(playing);
  playButton.addEventListener('click', () => {
    setPlaying(!playing);
    playButton.blur();  // so that space goes on working through the window's handler
  });
  speedSelect.addEventListener('change', () => { speed = Number(speedSelect.value); });
  slider.addEventListener('input', () => { time = Number(slider.value); dirty = true; });
  el('ghost').addEventListener('change', () => { dirty = true; });
  el('home').addEventListener('click', () => {
    camera.position.copy(home.position);
    controls.target.copy(home.target);
    controls.update();
    dirty = true;
  });
  window.addEventListener('keydown', (e) => {
    // Keys the focused control handles itself (space on a button, arrows on the slider).
    if (['SELECT', 'INPUT', 'BUTTON'].includes(e.target.tagName)) return;
    if (e.code === 'Space') {
      e.preventDefault();
      setPlaying(!playing);
    } else if (e.code === 'ArrowLeft' || e.code === 'ArrowRight') {
      // One logged row back or on.
      const i = rowAt(time) + (e.code === 'ArrowLeft' ? -1 : 1);
      time = col.time[Math.min(Math.max(i, 0), n - 1)];
      dirty = true;
    }
  });
  window.addEventListener('resize', () => {
    if (params.has('size')) return;
    width = window.innerWidth;
    height = window.innerHeight;
    camera.aspect = width / height;
    camera.updateProjectionMatrix();
    renderer.setSize(width, height);
    dirty = true;
  });

  /** Where the closed panel lies on screen (CSS px), for the tests' pixel comparison. */
  function panelRect() {
    if (!panelMesh) return null;
    const saved = leaf.rotation.z;
    leaf.rotation.z = 0;
    scene.updateMatrixWorld(true);
    camera.updateMatrixWorld(true);
    const p = panelMesh.geometry.parameters;
    let xmin = Infinity; let xmax = -Infinity; let ymin = Infinity; let ymax = -Infinity;
    for (const sx of [-0.5, 0.5]) for (const sy of [-0.5, 0.5]) for (const sz of [-0.5, 0.5]) {
      const q = v3(sx * p.width, sy * p.height, sz * p.depth)
        .applyMatrix4(panelMesh.matrixWorld).project(camera);
      const x = (q.x + 1) / 2 * width;
      const y = (1 - q.y) / 2 * height;
      xmin = Math.min(xmin, x); xmax = Math.max(xmax, x);
      ymin = Math.min(ymin, y); ymax = Math.max(ymax, y);
    }
    leaf.rotation.z = saved;
    scene.updateMatrixWorld(true);
    return [xmin, ymin, xmax, ymax].map((v) => Math.round(v));
  }

  function frame(now) {
    if (playing) {
      if (last !== null) time += speed * (now - last) / 1000;
      last = now;
      if (time >= t1) { time = t1; setPlaying(false); }
      dirty = true;
    }
    if (dirty) {
      const i = pose(time);
      slider.value = String(time);
      renderer.render(scene, camera);
      dirty = false;
      report.row = i;
      report.time = col.time[i];
    }
    requestAnimationFrame(frame);
  }

  // The first frame synchronously, so that the page is posed before the load event.
  camera.updateProjectionMatrix();
  report.panel_rect = panelRect();
  const built = performance.now();
  frame(performance.now());
  // Milliseconds from navigation start: the page parsed, the scene built, the first frame drawn.
  report.timing_ms = [started, built, performance.now()].map(Math.round);
  report.status = report.errors.length > 0 ? 'error' : 'ready';
  report.rows = n;
  report.object = g.object;
  report.three = THREE.REVISION;
  report.size = [width, height];
  el('amppi-report').textContent = JSON.stringify(report);
  document.body.setAttribute('data-status', report.status);
})();

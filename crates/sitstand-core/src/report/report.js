// The report's page script: the planar and the 3D animation and the interactive
// plots, all driven by one time cursor. Everything comes from the JSON embedded in
// the page (no network). `window.sitstandReport` lets a browser check drive it.
(function () {
  'use strict';
  window.onerror = function (msg) { document.body.dataset.jsError = String(msg); };
  var data = JSON.parse(document.getElementById('report-data').textContent);
  var runs = data.runs;
  var DEG = 180 / Math.PI;
  var state = { t: 0, playing: true, degrees: true, yaw: -35, pitch: 15, zoom: 1 };
  var slider = document.getElementById('slider');
  var play = document.getElementById('play');
  var label = document.getElementById('time');
  var degBox = document.getElementById('degrees');
  var tEnd = 0;
  runs.forEach(function (r) {
    if (r.time.length) tEnd = Math.max(tEnd, r.time[r.time.length - 1]);
    r.ft = r.frames.map(function (f) { return f.t; });
    r.ft3 = r.frames3d.map(function (f) { return f.t; });
  });

  // ---- helpers ----
  function lowerIndex(ts, t) {
    var lo = 0, hi = ts.length - 1;
    if (hi < 0) return -1;
    if (t <= ts[0]) return 0;
    if (t >= ts[hi]) return hi;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
    return lo;
  }
  function nearestIndex(ts, t) {
    var i = lowerIndex(ts, t);
    if (i >= 0 && i + 1 < ts.length && t - ts[i] > ts[i + 1] - t) i += 1;
    return i;
  }
  function valueAt(ts, ys, t) {
    var i = lowerIndex(ts, t);
    if (i < 0 || ys[i] === null) return null;
    if (i + 1 >= ts.length || t <= ts[i] || ys[i + 1] === null) return ys[i];
    var a = (t - ts[i]) / (ts[i + 1] - ts[i]);
    return ys[i] + a * (ys[i + 1] - ys[i]);
  }
  function niceStep(span, n) {
    var raw = span / Math.max(n, 1), p = Math.pow(10, Math.floor(Math.log10(raw))), m = raw / p;
    return (m < 1.5 ? 1 : m < 3 ? 2 : m < 7 ? 5 : 10) * p;
  }
  function niceForce(f) {
    var p = Math.pow(10, Math.floor(Math.log10(f))), m = f / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
  }
  function fmt(v) {
    if (v === null || !isFinite(v)) return '–';
    var a = Math.abs(v);
    return a >= 1000 ? v.toFixed(0) : a >= 10 ? v.toFixed(1) : a >= 0.1 ? v.toFixed(3) : v.toPrecision(3);
  }
  function arrow(ctx, x0, y0, x1, y1, colour) {
    ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
    if (Math.hypot(x1 - x0, y1 - y0) < 2) return;
    var a = Math.atan2(y1 - y0, x1 - x0);
    ctx.beginPath(); ctx.moveTo(x1, y1);
    ctx.lineTo(x1 - 10 * Math.cos(a - 0.4), y1 - 10 * Math.sin(a - 0.4));
    ctx.lineTo(x1 - 10 * Math.cos(a + 0.4), y1 - 10 * Math.sin(a + 0.4));
    ctx.closePath(); ctx.fill();
  }
  // a scale bar: `pxPerN` pixels per newton, a round force about 70 px long
  function scaleBar(ctx, x, y, pxPerN, colour, what) {
    if (!(pxPerN > 0) || !isFinite(pxPerN)) return;
    var f = niceForce(70 / pxPerN), len = f * pxPerN;
    ctx.strokeStyle = colour; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x + len, y); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(x, y - 4); ctx.lineTo(x, y + 4); ctx.moveTo(x + len, y - 4); ctx.lineTo(x + len, y + 4); ctx.stroke();
    ctx.fillStyle = '#333'; ctx.font = '12px sans-serif';
    ctx.fillText(what + ': ' + fmt(f) + ' N', x + len + 8, y + 4);
  }

  // ---- the planar animation ----
  var planar = (function () {
    var canvas = document.getElementById('stage');
    var withFrames = runs.filter(function (r) { return r.frames.length; });
    if (!canvas || !withFrames.length) return null;
    var ctx = canvas.getContext('2d');
    var xs = [], ys = [];
    withFrames.forEach(function (r) {
      r.frames.forEach(function (f) { f.segments.forEach(function (s) { xs.push(s[0], s[2]); ys.push(s[1], s[3]); }); });
      ys.push(r.geometry.floor_y);
      if (r.geometry.foot) xs.push(r.geometry.foot[0], r.geometry.foot[1]);
    });
    var box = {
      xmin: Math.min.apply(null, xs) - 0.45, xmax: Math.max.apply(null, xs) + 0.45,
      ymin: Math.min.apply(null, ys) - 0.05, ymax: Math.max.apply(null, ys) + 0.2
    };
    var scale = Math.min(canvas.width / (box.xmax - box.xmin), (canvas.height - 30) / (box.ymax - box.ymin));
    function X(x) { return (x - box.xmin) * scale; }
    function Y(y) { return canvas.height - 30 - (y - box.ymin) * scale; }
    // metres per newton such that every arrow of the run stays in the view box
    function fit(items, k) {
      items.forEach(function (a) {
        var lim = [[a[2], box.xmax - a[0], a[0] - box.xmin], [a[3], box.ymax - a[1], a[1] - box.ymin]];
        lim.forEach(function (l) {
          if (l[0] > 0 && l[1] > 0) k = Math.min(k, l[1] / l[0]);
          if (l[0] < 0 && l[2] > 0) k = Math.min(k, l[2] / -l[0]);
        });
      });
      return k;
    }
    withFrames.forEach(function (r) {
      var fs = r.frames.filter(function (f) { return f.force; }).map(function (f) { return f.force; });
      var gs = r.frames.filter(function (f) { return f.grf; }).map(function (f) { return f.grf; });
      var big = function (v) { return v.reduce(function (m, a) { return Math.max(m, Math.hypot(a[2], a[3])); }, 1e-9); };
      r.kForce = fit(fs, 0.4 / big(fs));
      r.kGrf = fit(gs, 0.9 / big(gs));
    });
    function drawRun(r, i, t) {
      var g = r.geometry;
      ctx.globalAlpha = i === 0 ? 1.0 : 0.55;
      ctx.strokeStyle = '#777'; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(0, Y(g.floor_y)); ctx.lineTo(canvas.width, Y(g.floor_y)); ctx.stroke();
      if (g.chair && i === 0) {
        ctx.fillStyle = '#d9cbb3';
        ctx.fillRect(X(g.chair[0]), Y(g.chair[2]), X(g.chair[1]) - X(g.chair[0]), 6);
        ctx.fillRect(X(g.chair[1]) - 4, Y(g.chair[2] + 0.45), 4, Y(g.floor_y) - Y(g.chair[2] + 0.45));
        ctx.fillRect(X(g.chair[0]), Y(g.chair[2]), 4, Y(g.floor_y) - Y(g.chair[2]));
      }
      if (g.foot) {
        ctx.strokeStyle = '#8c564b'; ctx.lineWidth = 6;
        ctx.beginPath(); ctx.moveTo(X(g.foot[0]), Y(g.floor_y)); ctx.lineTo(X(g.foot[1]), Y(g.floor_y)); ctx.stroke();
      }
      var f = r.frames[nearestIndex(r.ft, t)];
      if (!f) return;
      f.segments.forEach(function (s, k) {
        ctx.strokeStyle = r.colours[k]; ctx.lineWidth = 7; ctx.lineCap = 'round';
        ctx.beginPath(); ctx.moveTo(X(s[0]), Y(s[1])); ctx.lineTo(X(s[2]), Y(s[3])); ctx.stroke();
        ctx.fillStyle = '#333'; ctx.beginPath(); ctx.arc(X(s[0]), Y(s[1]), 3.5, 0, 7); ctx.fill();
      });
      ctx.fillStyle = 'black'; ctx.beginPath(); ctx.arc(X(f.com[0]), Y(f.com[1]), 6, 0, 7); ctx.fill();
      if (f.grf) arrow(ctx, X(f.grf[0]), Y(f.grf[1]), X(f.grf[0] + r.kGrf * f.grf[2]), Y(f.grf[1] + r.kGrf * f.grf[3]), '#17becf');
      if (f.zmp !== null) {
        ctx.fillStyle = '#d62728';
        ctx.beginPath(); ctx.moveTo(X(f.zmp), Y(g.floor_y)); ctx.lineTo(X(f.zmp) - 7, Y(g.floor_y) + 12); ctx.lineTo(X(f.zmp) + 7, Y(g.floor_y) + 12); ctx.fill();
      }
      if (f.force) {
        var k = r.kForce;
        arrow(ctx, X(f.force[0]), Y(f.force[1]), X(f.force[0] + k * f.force[2]), Y(f.force[1] + k * f.force[3]), '#e377c2');
      }
    }
    function draw(t) {
      ctx.clearRect(0, 0, canvas.width, canvas.height);
      withFrames.forEach(function (r, i) { drawRun(r, i, t); });
      ctx.globalAlpha = 1.0;
      var r = withFrames[0], y = canvas.height - 10;
      if (r.frames.some(function (f) { return f.force; })) { scaleBar(ctx, 10, y, r.kForce * scale, '#e377c2', 'interaction force'); y -= 16; }
      if (r.frames.some(function (f) { return f.grf; })) scaleBar(ctx, 10, y, r.kGrf * scale, '#17becf', 'ground reaction');
    }
    return { draw: draw };
  })();

  // ---- the 3D view: a hand-written perspective projection ----
  var view3d = (function () {
    var canvas = document.getElementById('stage3d');
    var withFrames = runs.filter(function (r) { return r.frames3d.length; });
    if (!canvas || !withFrames.length) return null;
    var ctx = canvas.getContext('2d');
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity], fmax = 1e-9;
    withFrames.forEach(function (r) {
      r.frames3d.forEach(function (f) {
        f.joints.concat([f.left_ankle, f.head]).forEach(function (p) {
          for (var k = 0; k < 3; k++) if (isFinite(p[k])) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); }
        });
        [f.left_force, f.right_force].forEach(function (F) { if (F) fmax = Math.max(fmax, Math.hypot(F[0], F[1], F[2])); });
      });
    });
    lo[1] = Math.min(lo[1], 0);
    var centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
    var size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.5);
    var D0 = 3 * size, focal = 0.75 * canvas.height * D0 / size;
    var kF = 0.45 * size / fmax; // metres per newton: the largest ankle force is 45 % of the figure
    function project(p) {
      var cy = Math.cos(state.yaw / DEG), sy = Math.sin(state.yaw / DEG);
      var cp = Math.cos(state.pitch / DEG), sp = Math.sin(state.pitch / DEG);
      var x = p[0] - centre[0], y = p[1] - centre[1], z = p[2] - centre[2];
      var x1 = cy * x + sy * z, z1 = -sy * x + cy * z;
      var y2 = cp * y - sp * z1, z2 = sp * y + cp * z1;
      var depth = Math.max(D0 / state.zoom - z2, 0.05 * size);
      return [canvas.width / 2 + focal * x1 / depth, canvas.height / 2 - focal * y2 / depth, depth];
    }
    function line(a, b, colour, width) {
      var p = project(a), q = project(b);
      ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.lineCap = 'round';
      ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
    }
    function ground() {
      var step = 0.25, n = Math.ceil((0.6 * size + 0.5) / step);
      for (var i = -n; i <= n; i++) {
        var c = i === 0 ? '#bbb' : '#e3e3e3';
        line([centre[0] + i * step, 0, centre[2] - n * step], [centre[0] + i * step, 0, centre[2] + n * step], c, 1);
        line([centre[0] - n * step, 0, centre[2] + i * step], [centre[0] + n * step, 0, centre[2] + i * step], c, 1);
      }
      // world axes at the corner of the grid: x red, y green, z blue
      var o = [centre[0] - n * step, 0, centre[2] - n * step];
      line(o, [o[0] + 0.3, 0, o[2]], '#d62728', 2);
      line(o, [o[0], 0.3, o[2]], '#2ca02c', 2);
      line(o, [o[0], 0, o[2] + 0.3], '#1f77b4', 2);
    }
    var COLOURS = ['#1f77b4', '#ff7f0e', '#7f7f7f', '#2ca02c', '#bcbd22', '#17becf'];
    function drawRun(r, i, t) {
      var f = r.frames3d[nearestIndex(r.ft3, t)];
      if (!f) return;
      var j = f.joints, mid = [0.5 * (j[6][0] + j[7][0]), 0.5 * (j[6][1] + j[7][1]), 0.5 * (j[6][2] + j[7][2])];
      // right shank, right thigh, pelvis, trunk, left thigh, left shank; far ones first
      var segs = [[j[0], j[3]], [j[3], j[4]], [j[4], j[7]], [mid, f.head], [j[7], j[10]], [j[10], f.left_ankle]];
      var order = segs.map(function (s, k) { return [k, project(s[0])[2] + project(s[1])[2]]; });
      order.sort(function (a, b) { return b[1] - a[1]; });
      ctx.globalAlpha = i === 0 ? 1.0 : 0.5;
      order.forEach(function (o) {
        var s = segs[o[0]], w = Math.max(2, 9 * D0 / (0.5 * o[1]));
        if (isFinite(s[1][0])) line(s[0], s[1], COLOURS[o[0]], w);
      });
      j.concat([f.left_ankle]).forEach(function (p) {
        var q = project(p);
        ctx.fillStyle = '#333'; ctx.beginPath(); ctx.arc(q[0], q[1], 4, 0, 7); ctx.fill();
      });
      // the ankles on the ground, and the forces there
      [[j[0], f.right_force], [f.left_ankle, f.left_force]].forEach(function (a) {
        var p = project(a[0]);
        ctx.fillStyle = '#8c564b'; ctx.fillRect(p[0] - 6, p[1] - 3, 12, 6);
        if (!a[1]) return;
        var F = a[1], q = project([a[0][0] + kF * F[0], a[0][1] + kF * F[1], a[0][2] + kF * F[2]]);
        arrow(ctx, p[0], p[1], q[0], q[1], '#9467bd');
      });
      ctx.globalAlpha = 1.0;
    }
    function draw(t) {
      ctx.clearRect(0, 0, canvas.width, canvas.height);
      ground();
      withFrames.forEach(function (r, i) { drawRun(r, i, t); });
      // the scale of the force arrows at the figure's depth
      var a = project(centre), b = project([centre[0] + 1, centre[1], centre[2]]);
      var c = project([centre[0], centre[1], centre[2] + 1]);
      var pxPerM = Math.max(Math.hypot(b[0] - a[0], b[1] - a[1]), Math.hypot(c[0] - a[0], c[1] - a[1]));
      scaleBar(ctx, 10, canvas.height - 12, kF * pxPerM, '#9467bd', 'force at an ankle (at the figure\'s depth)');
      ctx.fillStyle = '#555'; ctx.font = '12px sans-serif';
      ctx.fillText('yaw ' + state.yaw.toFixed(0) + '°, pitch ' + state.pitch.toFixed(0) + '°, zoom ' + state.zoom.toFixed(2) + ' (drag to rotate, wheel to zoom)', 10, 16);
      canvas.dataset.yaw = state.yaw.toFixed(1);
      canvas.dataset.pitch = state.pitch.toFixed(1);
      canvas.dataset.zoom = state.zoom.toFixed(3);
    }
    var drag = null;
    canvas.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY]; e.preventDefault(); });
    window.addEventListener('mouseup', function () { drag = null; });
    window.addEventListener('mousemove', function (e) {
      if (!drag) return;
      state.yaw += 0.5 * (e.clientX - drag[0]);
      state.pitch = Math.max(-89, Math.min(89, state.pitch + 0.5 * (e.clientY - drag[1])));
      drag = [e.clientX, e.clientY];
      render();
    });
    canvas.addEventListener('wheel', function (e) {
      state.zoom = Math.max(0.3, Math.min(6, state.zoom * Math.exp(-0.0015 * e.deltaY)));
      e.preventDefault();
      render();
    }, { passive: false });
    return { draw: draw };
  })();

  // ---- interactive plots ----
  var M = { l: 64, r: 200, t: 26, b: 40 };
  var plots = [];
  function plotRanges(spec, k) {
    var xs = [Infinity, -Infinity], ys = [Infinity, -Infinity];
    function addX(v) { if (v !== null && isFinite(v)) { xs[0] = Math.min(xs[0], v); xs[1] = Math.max(xs[1], v); } }
    function addY(v) { if (v !== null && isFinite(v)) { ys[0] = Math.min(ys[0], v * k); ys[1] = Math.max(ys[1], v * k); } }
    spec.series.forEach(function (s) {
      (spec.xy ? s.x : runs[s.run].time).forEach(addX);
      s.y.forEach(addY);
    });
    spec.bands.forEach(function (b) { b.x.forEach(addX); b.lo.forEach(addY); b.hi.forEach(addY); });
    spec.hlines.forEach(function (h) { addY(h.y); });
    if (!isFinite(xs[0])) { xs = [0, 1]; ys = [0, 1]; }
    var pad = function (r) { var d = Math.max(r[1] - r[0], 1e-9); return [r[0] - 0.05 * d, r[1] + 0.05 * d]; };
    return [pad(xs), pad(ys)];
  }
  function makePlot(spec, canvas) {
    var p = { spec: spec, canvas: canvas, ctx: canvas.getContext('2d'), base: document.createElement('canvas') };
    p.base.width = canvas.width; p.base.height = canvas.height;
    p.w = canvas.width - M.l - M.r; p.h = canvas.height - M.t - M.b;
    canvas.addEventListener('mousemove', function (e) {
      var rect = canvas.getBoundingClientRect();
      var px = (e.clientX - rect.left) * canvas.width / rect.width, py = (e.clientY - rect.top) * canvas.height / rect.height;
      if (px < M.l || px > M.l + p.w || py < M.t || py > M.t + p.h) return;
      var t = spec.xy ? nearestTime(p, px, py) : p.xr[0] + (px - M.l) / p.w * (p.xr[1] - p.xr[0]);
      if (t === null) return;
      pause();
      setTime(t);
    });
    return p;
  }
  function nearestTime(p, px, py) {
    var best = null, bd = Infinity;
    p.spec.series.forEach(function (s) {
      s.x.forEach(function (x, i) {
        if (x === null || s.y[i] === null) return;
        var d = Math.hypot(p.X(x) - px, p.Y(s.y[i] * p.k) - py);
        if (d < bd) { bd = d; best = runs[s.run].time[i]; }
      });
    });
    return best;
  }
  function drawBase(p) {
    var spec = p.spec, k = spec.angle && state.degrees ? DEG : 1;
    var r = plotRanges(spec, k), xr = r[0], yr = r[1];
    if (spec.equal_aspect) {
      var s = Math.max((xr[1] - xr[0]) / p.w, (yr[1] - yr[0]) / p.h), cx = 0.5 * (xr[0] + xr[1]), cy = 0.5 * (yr[0] + yr[1]);
      xr = [cx - 0.5 * s * p.w, cx + 0.5 * s * p.w]; yr = [cy - 0.5 * s * p.h, cy + 0.5 * s * p.h];
    }
    p.k = k; p.xr = xr; p.yr = yr;
    p.X = function (x) { return M.l + (x - xr[0]) / (xr[1] - xr[0]) * p.w; };
    p.Y = function (y) { return M.t + p.h - (y - yr[0]) / (yr[1] - yr[0]) * p.h; };
    var c = p.base.getContext('2d'), W = p.base.width, H = p.base.height;
    c.clearRect(0, 0, W, H); c.fillStyle = 'white'; c.fillRect(0, 0, W, H);
    c.font = '11px sans-serif'; c.fillStyle = '#444'; c.strokeStyle = '#ececec'; c.lineWidth = 1;
    var sx = niceStep(xr[1] - xr[0], 8), sy = niceStep(yr[1] - yr[0], 6), v;
    c.textAlign = 'center';
    for (v = Math.ceil(xr[0] / sx) * sx; v <= xr[1]; v += sx) {
      c.beginPath(); c.moveTo(p.X(v), M.t); c.lineTo(p.X(v), M.t + p.h); c.stroke();
      c.fillText(fmt(Math.abs(v) < 1e-12 ? 0 : v), p.X(v), M.t + p.h + 14);
    }
    c.textAlign = 'right';
    for (v = Math.ceil(yr[0] / sy) * sy; v <= yr[1]; v += sy) {
      c.beginPath(); c.moveTo(M.l, p.Y(v)); c.lineTo(M.l + p.w, p.Y(v)); c.stroke();
      c.fillText(fmt(Math.abs(v) < 1e-12 ? 0 : v), M.l - 5, p.Y(v) + 4);
    }
    c.strokeStyle = '#888'; c.strokeRect(M.l, M.t, p.w, p.h);
    c.textAlign = 'center'; c.fillStyle = '#222'; c.font = 'bold 13px sans-serif';
    c.fillText(spec.title, M.l + p.w / 2, 16);
    c.font = '12px sans-serif';
    c.fillText(spec.x_desc, M.l + p.w / 2, H - 8);
    c.save(); c.translate(14, M.t + p.h / 2); c.rotate(-Math.PI / 2);
    c.fillText(spec.angle && state.degrees ? spec.y_desc_deg : spec.y_desc, 0, 0); c.restore();
    c.save(); c.beginPath(); c.rect(M.l, M.t, p.w, p.h); c.clip();
    spec.bands.forEach(function (b) {
      c.globalAlpha = 0.18; c.fillStyle = b.colour; c.beginPath();
      b.x.forEach(function (x, i) { c.lineTo(p.X(x), p.Y(b.lo[i] * k)); });
      for (var i = b.x.length - 1; i >= 0; i--) c.lineTo(p.X(b.x[i]), p.Y(b.hi[i] * k));
      c.fill(); c.globalAlpha = 1;
    });
    c.setLineDash([6, 4]); c.strokeStyle = 'rgba(0,0,0,0.6)';
    spec.hlines.forEach(function (h) { c.beginPath(); c.moveTo(M.l, p.Y(h.y * k)); c.lineTo(M.l + p.w, p.Y(h.y * k)); c.stroke(); });
    spec.series.forEach(function (s) {
      var xs = spec.xy ? s.x : runs[s.run].time, pen = false;
      c.setLineDash(s.dashed ? [8, 5] : []); c.strokeStyle = s.colour; c.lineWidth = 2; c.beginPath();
      s.y.forEach(function (y, i) {
        if (y === null || xs[i] === null) { pen = false; return; }
        if (pen) c.lineTo(p.X(xs[i]), p.Y(y * k)); else c.moveTo(p.X(xs[i]), p.Y(y * k));
        pen = true;
      });
      c.stroke();
    });
    c.restore(); c.setLineDash([]);
  }
  // the cursor, and the legend with each curve's value at the cursor's time
  function drawCursor(p, t) {
    var c = p.ctx, spec = p.spec, n = spec.series.length + spec.hlines.filter(function (h) { return h.label; }).length;
    c.drawImage(p.base, 0, 0);
    var step = Math.max(9, Math.min(16, (p.canvas.height - M.t - 24) / Math.max(n, 1)));
    var y = M.t + 22, lx = M.l + p.w + 10, cursorX = null;
    c.font = Math.min(12, step - 2) + 'px sans-serif'; c.textAlign = 'left'; c.fillStyle = '#222';
    c.fillText('t = ' + t.toFixed(2) + ' s', lx, M.t + 6);
    spec.series.forEach(function (s) {
      var ts = runs[s.run].time, v, text;
      if (spec.xy) {
        var i = nearestIndex(ts, t);
        v = i >= 0 ? [s.x[i], s.y[i]] : [null, null];
        if (v[0] !== null && v[1] !== null) {
          var px = p.X(v[0]), py = p.Y(v[1] * p.k);
          if (cursorX === null) cursorX = px;
          c.fillStyle = s.colour; c.beginPath(); c.arc(px, py, 5, 0, 7); c.fill();
        }
        text = s.label + '  ' + fmt(v[0]) + ', ' + fmt(v[1] === null ? null : v[1] * p.k);
      } else {
        v = valueAt(ts, s.y, t);
        text = s.label + '  ' + fmt(v === null ? null : v * p.k);
      }
      c.strokeStyle = s.colour; c.lineWidth = 2; c.setLineDash(s.dashed ? [4, 3] : []);
      c.beginPath(); c.moveTo(lx, y - 4); c.lineTo(lx + 16, y - 4); c.stroke(); c.setLineDash([]);
      c.fillStyle = '#222'; c.fillText(text, lx + 20, y);
      y += step;
    });
    spec.hlines.forEach(function (h) {
      if (!h.label) return;
      c.strokeStyle = '#666'; c.setLineDash([4, 3]); c.beginPath(); c.moveTo(lx, y - 4); c.lineTo(lx + 16, y - 4); c.stroke(); c.setLineDash([]);
      c.fillStyle = '#222'; c.fillText(h.label + '  ' + fmt(h.y * p.k), lx + 20, y); y += step;
    });
    if (!spec.xy) {
      cursorX = p.X(t);
      c.strokeStyle = 'rgba(200,0,0,0.8)'; c.lineWidth = 1.5;
      c.beginPath(); c.moveTo(cursorX, M.t); c.lineTo(cursorX, M.t + p.h); c.stroke();
    }
    p.cursorX = cursorX;
    p.canvas.dataset.cursorX = cursorX === null ? '' : cursorX.toFixed(1);
  }
  Array.prototype.forEach.call(document.querySelectorAll('canvas.plot'), function (canvas) {
    var spec = data.plots[parseInt(canvas.dataset.plot, 10)];
    if (spec) plots.push(makePlot(spec, canvas));
  });
  function redrawPlots() { plots.forEach(drawBase); }

  // ---- one time for everything ----
  var drawn = 0;
  function render() {
    var t = state.t;
    if (planar) planar.draw(t);
    if (view3d) view3d.draw(t);
    plots.forEach(function (p) { drawCursor(p, t); });
    slider.value = String(t);
    label.textContent = 't = ' + t.toFixed(2) + ' s';
    drawn += 1;
    document.body.dataset.framesDrawn = String(drawn);
    document.body.dataset.time = t.toFixed(3);
  }
  function setTime(t) { state.t = Math.max(0, Math.min(tEnd, isFinite(t) ? t : 0)); render(); }
  function pause() { state.playing = false; play.textContent = 'Play'; }
  var clock = 0, last = null;
  slider.max = String(tEnd); slider.step = String(tEnd / 500 || 0.01);
  slider.oninput = function () { pause(); setTime(parseFloat(slider.value)); };
  play.onclick = function () {
    state.playing = !state.playing; play.textContent = state.playing ? 'Pause' : 'Play'; last = null;
    if (state.playing && state.t >= tEnd) clock = 0; else clock = state.t;
  };
  degBox.onchange = function () { state.degrees = degBox.checked; redrawPlots(); render(); };
  function tick(now) {
    if (state.playing) {
      if (last !== null) { clock += (now - last) / 1000; if (clock > tEnd + 0.8) clock = 0; }
      last = now;
      setTime(Math.min(clock, tEnd));
    }
    window.requestAnimationFrame(tick);
  }
  // `#t=0.5&yaw=30&pitch=20&zoom=1.5&deg=0&solo=view3d`: a paused view at that time and
  // camera, showing only that element
  var args = {};
  (window.location.hash.slice(1) + '&' + window.location.search.slice(1)).split('&').forEach(function (kv) {
    var a = kv.split('='); if (a[0]) args[a[0]] = decodeURIComponent(a[1] || '');
  });
  ['yaw', 'pitch', 'zoom'].forEach(function (k) { if (args[k] !== undefined && isFinite(parseFloat(args[k]))) state[k] = parseFloat(args[k]); });
  state.pitch = Math.max(-89, Math.min(89, state.pitch)); state.zoom = Math.max(0.3, Math.min(6, state.zoom));
  if (args.deg === '0') { state.degrees = false; degBox.checked = false; }
  redrawPlots();
  if (args.t !== undefined) { pause(); setTime(parseFloat(args.t)); } else setTime(0);
  // `solo=ID`: that element and the time bar only (for screenshots)
  if (args.solo && document.getElementById(args.solo)) {
    Array.prototype.forEach.call(document.body.children, function (e) {
      if (e.id !== args.solo && !e.classList.contains('bar') && e.tagName !== 'SCRIPT') e.style.display = 'none';
    });
  }
  window.sitstandReport = {
    setTime: function (t) { pause(); setTime(t); return state.t; },
    time: function () { return state.t; },
    tEnd: tEnd,
    setCamera: function (yaw, pitch, zoom) {
      state.yaw = yaw; state.pitch = Math.max(-89, Math.min(89, pitch)); if (zoom) state.zoom = zoom; render();
    },
    cursors: function () { return plots.map(function (p) { return p.cursorX; }); }
  };
  window.requestAnimationFrame(tick);
})();

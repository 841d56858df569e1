// SPDX-License-Identifier: MIT
// The device page: its values now, the a_hv trend, the one-third-octave bands and the
// tuner's trend, drawn on canvases by the small plotting code below (no library).
'use strict';

(() => {
	const { el, setText, fmt, dur, age, getJSON, live } = HAV;
	const id = new URLSearchParams(location.search).get('id') || '';
	const INK = '#111820', GRID = '#c5ced8', MUTED = '#3d4a57';
	const C1 = '#14466e', C2 = '#b8560b', C3 = '#1d6b2f', EAV = '#8a4b00', ELV = '#a4161a';
	let doc = null, fetching = false, again = false, t0 = 0;

	setText(document.getElementById('dev-id'), id || '(none)');
	document.title = 'havtune — ' + (id || 'device');

	const facts = document.getElementById('facts');
	const factDefs = [
		['a8', 'A(8) today', (d) => fmt(d.a8, 3) + ' m/s²'],
		['ahv', 'a_hv now (1 s)', (d) => fmt(d.ahv, 2) + ' m/s²'],
		['points', 'Points', (d) => fmt(d.points, 0)],
		['tte', 'Time to EAV', (d) => dur(d.time_to_eav_s)],
		['ttl', 'Time to ELV', (d) => dur(d.time_to_elv_s)],
		['mode', 'Mode', (d) => d.mode || '–'],
		['source', 'Source', (d) => d.source || '–'],
		['operator', 'Operator', (d) => d.operator || '–'],
		['fop', 'f_op', (d) => fmt(d.f_op_hz, 1) + ' Hz'],
		['fi', 'Target f_I', (d) => fmt(d.target_f_i_hz, 1) + ' Hz'],
		['p', 'Pressure', (d) => fmt(d.pressure_pa, 0) + ' Pa'],
		['t', '|T| at f_op', (d) => fmt(d.transmissibility, 3)],
		['coh', 'Coherence γ²', (d) => fmt(d.coherence, 3)],
		['conf', 'Tuner confidence', (d) => d.confidence === null ? '–' :
			Math.round(d.confidence * 100) + ' %'],
		['flags', 'Validity now', (d) => d.flags.length ? d.flags.join(' ') : 'ok'],
		['seen', 'Flags seen today', (d) => d.flags_seen.length ? d.flags_seen.join(' ') : 'none'],
		['age', 'Age', (d) => age(d.age_s)],
	];
	const factEl = {};
	factDefs.forEach(([k, label]) => {
		const w = el('div'), dt = el('dt', '', label), dd = el('dd', 'f-' + k);
		w.append(dt, dd);
		facts.appendChild(w);
		factEl[k] = dd;
	});
	function showFacts(d) {
		factDefs.forEach(([k, , f]) => setText(factEl[k], f(d)));
		factEl.flags.className = 'f-flags ' + (d.flags.length ? 'flag-bad' : 'flag-ok');
	}

	/* ---- plotting: a canvas at the device's pixel ratio, axes with round ticks ---- */
	function surface(cv) {
		const r = window.devicePixelRatio || 1, w = cv.clientWidth, h = cv.clientHeight;
		if (cv.width !== Math.round(w * r) || cv.height !== Math.round(h * r)) {
			cv.width = Math.round(w * r);
			cv.height = Math.round(h * r);
		}
		const g = cv.getContext('2d');
		g.setTransform(r, 0, 0, r, 0, 0);
		g.clearRect(0, 0, w, h);
		g.font = '12px system-ui, sans-serif';
		return { g, w, h };
	}
	function ticks(lo, hi, n) {
		const span = hi - lo || 1, raw = span / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
		const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
		const out = [];
		for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step)
			out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
		return out;
	}
	function range(vals, floor0) {
		const f = vals.filter((v) => typeof v === 'number' && isFinite(v));
		if (!f.length)
			return null;
		let lo = Math.min(...f), hi = Math.max(...f);
		if (floor0)
			lo = Math.min(0, lo);
		if (hi - lo < 1e-9)
			hi = lo + 1;
		return [lo, hi + (hi - lo) * 0.05];
	}
	/* A frame: x from xlo..xhi, y from ylo..yhi; returns the mapping. */
	function frame(s, xr, yr, xlabel, ylabel, pad) {
		const L = pad.l, R = s.w - pad.r, T = 10, B = s.h - 28, g = s.g;
		const X = (x) => L + (x - xr[0]) / (xr[1] - xr[0]) * (R - L);
		const Y = (y) => B - (y - yr[0]) / (yr[1] - yr[0]) * (B - T);
		g.strokeStyle = GRID;
		g.fillStyle = MUTED;
		g.lineWidth = 1;
		g.textAlign = 'right';
		g.textBaseline = 'middle';
		ticks(yr[0], yr[1], 4).forEach((v) => {
			g.beginPath(); g.moveTo(L, Y(v)); g.lineTo(R, Y(v)); g.stroke();
			g.fillText(String(+v.toPrecision(3)), L - 4, Y(v));
		});
		g.textAlign = 'center';
		g.textBaseline = 'top';
		if (xlabel)
			g.fillText(xlabel, (L + R) / 2, B + 14);
		g.save();
		g.translate(10, (T + B) / 2);
		g.rotate(-Math.PI / 2);
		g.textBaseline = 'top';
		g.fillText(ylabel, 0, -6);
		g.restore();
		g.strokeStyle = INK;
		g.strokeRect(L, T, R - L, B - T);
		return { X, Y, L, R, T, B };
	}
	function line(s, m, pts, color, dash) {
		const g = s.g;
		g.strokeStyle = color;
		g.lineWidth = 2;
		g.setLineDash(dash || []);
		g.beginPath();
		let on = false;
		pts.forEach(([x, y]) => {
			if (typeof y !== 'number' || !isFinite(y)) { on = false; return; }
			if (on) g.lineTo(m.X(x), m.Y(y)); else g.moveTo(m.X(x), m.Y(y));
			on = true;
		});
		g.stroke();
		g.setLineDash([]);
	}
	function legend(s, m, items) {
		const g = s.g;
		let x = m.L + 8;
		g.textAlign = 'left';
		g.textBaseline = 'top';
		items.forEach(([label, color]) => {
			g.fillStyle = color;
			g.fillRect(x, m.T + 6, 14, 3);
			g.fillStyle = INK;
			g.fillText(label, x + 18, m.T + 1);
			x += g.measureText(label).width + 34;
		});
	}
	function xTicks(s, m, vals, f) {
		const g = s.g;
		g.fillStyle = MUTED;
		g.textAlign = 'center';
		g.textBaseline = 'top';
		vals.forEach((v) => g.fillText(f(v), m.X(v), m.B + 2));
	}

	function drawAhv() {
		const s = surface(document.getElementById('c-ahv'));
		const pts = doc.ahv_trend.map((p) => [p[0], p[1]]);
		const yr = range(pts.map((p) => p[1]), true) || [0, 1];
		const m = frame(s, [-120, 0], yr, 'seconds before now', 'a_hv m/s²', { l: 48, r: 10 });
		xTicks(s, m, [-120, -90, -60, -30, 0], (v) => String(v));
		line(s, m, pts, C1);
		legend(s, m, [['a_hv (1 s running r.m.s.)', C1]]);
		const last = pts.length ? pts[pts.length - 1][1] : null;
		setText(document.getElementById('s-ahv'), pts.length ?
			'Latest ' + fmt(last, 2) + ' m/s²; over ' + pts.length + ' points: min ' +
			fmt(yr[0] === 0 ? Math.min(...pts.map((p) => p[1])) : yr[0], 2) + ', max ' +
			fmt(Math.max(...pts.map((p) => p[1])), 2) + ' m/s².' : 'No exposure yet.');
	}
	function drawBands() {
		const s = surface(document.getElementById('c-bands'));
		const b = doc.spectrum;
		if (!b.length) {
			frame(s, [0, 1], [0, 1], '', 'm/s²', { l: 48, r: 10 });
			setText(document.getElementById('s-bands'), 'No spectrum from this device (yet).');
			return;
		}
		const yr = range(b.flatMap((x) => [x[1], x[2]]), true);
		const m = frame(s, [0, b.length], yr, 'one-third-octave band centre, Hz', 'r.m.s. m/s²',
			{ l: 48, r: 10 });
		const w = (m.R - m.L) / b.length, g = s.g;
		b.forEach((x, i) => {
			const x0 = m.L + i * w;
			[[x[1], C1, 0], [x[2], C2, 1]].forEach(([v, c, k]) => {
				if (typeof v !== 'number' || !isFinite(v)) return;
				g.fillStyle = c;
				g.fillRect(x0 + w * (0.1 + 0.4 * k), m.Y(v), w * 0.38, m.B - m.Y(v));
			});
		});
		g.fillStyle = MUTED;
		g.textAlign = 'center';
		g.textBaseline = 'top';
		const every = Math.max(1, Math.ceil(b.length / Math.max(1, (m.R - m.L) / 40)));
		b.forEach((x, i) => {
			if (i % every === 0)
				g.fillText(String(+x[0].toPrecision(3)), m.L + (i + 0.5) * w, m.B + 2);
		});
		legend(s, m, [['unweighted', C1], ['Wh-weighted', C2]]);
		let top = 0;
		b.forEach((x, i) => { if (x[2] > b[top][2]) top = i; });
		setText(document.getElementById('s-bands'), b.length + ' bands ' + fmt(b[0][0], 1) +
			'–' + fmt(b[b.length - 1][0], 0) + ' Hz; the largest weighted band ' +
			fmt(b[top][0], 1) + ' Hz, ' + fmt(b[top][2], 2) + ' m/s².');
	}
	function drawTuner() {
		const s = surface(document.getElementById('c-tuner'));
		const t = doc.tuner_trend;
		const fr = range(t.flatMap((p) => [p[1], p[2]]), false) || [0, 1];
		const pr = range(t.map((p) => p[3]), true) || [0, 1];
		const m = frame(s, [-120, 0], fr, 'seconds before now', 'Hz', { l: 48, r: 52 });
		xTicks(s, m, [-120, -90, -60, -30, 0], (v) => String(v));
		line(s, m, t.map((p) => [p[0], p[1]]), C1);
		line(s, m, t.map((p) => [p[0], p[2]]), C2, [6, 4]);
		/* pressure on its own axis at the right */
		const Yp = (y) => m.B - (y - pr[0]) / (pr[1] - pr[0]) * (m.B - m.T);
		const g = s.g;
		g.fillStyle = C3;
		g.textAlign = 'left';
		g.textBaseline = 'middle';
		ticks(pr[0], pr[1], 4).forEach((v) => g.fillText(String(+v.toPrecision(3)), m.R + 4, Yp(v)));
		line(s, { X: m.X, Y: Yp }, t.map((p) => [p[0], p[3]]), C3, [2, 3]);
		legend(s, m, [['f_op', C1], ['target f_I', C2], ['pressure Pa (right)', C3]]);
		const last = t[t.length - 1];
		setText(document.getElementById('s-tuner'), last ? 'Latest f_op ' + fmt(last[1], 1) +
			' Hz, target f_I ' + fmt(last[2], 1) + ' Hz, pressure ' + fmt(last[3], 0) + ' Pa.' :
			'No set-point from this device (yet).');
	}
	function draw() {
		if (!doc)
			return;
		drawAhv();
		drawBands();
		drawTuner();
	}

	async function refresh() {
		if (!id)
			return;
		if (fetching) {
			again = true;
			return;
		}
		fetching = true;
		try {
			const r = await fetch('/api/device?id=' + encodeURIComponent(id), { cache: 'no-store' });
			HAV.toLogin(r);
			const missing = document.getElementById('missing');
			if (r.status === 404) {
				missing.hidden = false;
			} else if (r.ok) {
				missing.hidden = true;
				doc = await r.json();
				t0 = performance.now() / 1000 - doc.device.age_s;
				showFacts(doc.device);
				draw();
			}
		} catch (e) {
			/* shown by the banner */
		}
		fetching = false;
		if (again) {
			again = false;
			setTimeout(refresh, 1000);
		}
	}
	/* An event of this device: its values at once, the trends and bands at most once a
	 * second (one fetch of /api/device). */
	let pending = null;
	live((ev) => {
		if (ev.type !== 'device' || ev.device.id !== id)
			return;
		t0 = performance.now() / 1000 - ev.device.age_s;
		showFacts(ev.device);
		if (doc)
			doc.device = ev.device;
		if (!pending)
			pending = setTimeout(() => { pending = null; refresh(); }, 1000);
	}, refresh);
	setInterval(() => {
		if (doc) {
			doc.device.age_s = performance.now() / 1000 - t0;
			setText(factEl.age, age(doc.device.age_s));
		}
	}, 1000);
	window.addEventListener('resize', draw);
	refresh();
})();

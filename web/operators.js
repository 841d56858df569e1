// SPDX-License-Identifier: MIT
// The operators page: each person's day, with bars against the EAV and the ELV.
'use strict';

(() => {
	const { el, setText, fmt, dur, getJSON, live, fullNote } = HAV;
	const tbody = document.querySelector('#operators tbody');
	const empty = document.getElementById('empty');
	const rows = new Map();
	let full = null; /* the tools of a person when an event carried only some of them */

	/* A bar of A(8) against a limit, as a progressbar (aria-valuenow/min/max/text). */
	function bar(label) {
		const wrap = el('div'), b = el('div', 'bar'), fill = el('span');
		b.setAttribute('role', 'progressbar');
		b.setAttribute('aria-valuemin', '0');
		b.appendChild(fill);
		const l = el('div', 'bar-label', label);
		wrap.append(b, l);
		return { wrap, b, fill, l, label };
	}
	function setBar(x, a8, limit) {
		const frac = typeof a8 === 'number' && isFinite(a8) ? a8 / limit : 0;
		x.b.setAttribute('aria-valuemax', String(limit));
		x.b.setAttribute('aria-valuenow', fmt(a8, 3));
		x.b.setAttribute('aria-valuetext', fmt(a8, 2) + ' of ' + limit + ' m/s² (' +
			Math.round(frac * 100) + ' %)');
		x.b.setAttribute('aria-label', 'A(8) against the ' + x.label.split(' ')[0]);
		x.fill.style.width = Math.min(100, frac * 100).toFixed(1) + '%';
		x.b.classList.toggle('over', frac >= 1);
		x.b.classList.toggle('near', frac >= 0.8 && frac < 1);
		setText(x.l, x.label + ': ' + Math.round(frac * 100) + ' %');
	}
	function put(o) {
		const key = o.id + '\u0000' + o.day;
		let r = rows.get(key);
		if (!r) {
			const tr = el('tr');
			const c = {};
			['id', 'day', 'a8', 'points', 'status', 'bars', 'eav', 'elv', 'tools'].forEach((k) => {
				c[k] = el(k === 'id' ? 'th' : 'td', 'c-' + k);
				tr.appendChild(c[k]);
			});
			c.id.scope = 'row';
			c.a8.classList.add('num');
			c.points.classList.add('num');
			c.tools.classList.add('wrap');
			const beav = bar('EAV 2.5 m/s²'), belv = bar('ELV 5 m/s²');
			const bars = el('div', 'bars');
			bars.append(beav.wrap, belv.wrap);
			c.bars.appendChild(bars);
			tr.dataset.id = o.id;
			tr.dataset.day = o.day;
			r = { tr, c, beav, belv };
			rows.set(key, r);
			/* newest day first, then by name */
			const after = [...tbody.rows].find((x) => x.dataset.day < o.day ||
				(x.dataset.day === o.day && x.dataset.id > o.id));
			tbody.insertBefore(tr, after || null);
		}
		const c = r.c;
		setText(c.id, o.id);
		setText(c.day, o.day);
		setText(c.a8, fmt(o.a8, 3));
		setText(c.points, fmt(o.points, 0));
		setText(c.status, o.status.replace(/_/g, ' '));
		c.status.className = 'c-status st-' + o.status;
		setBar(r.beav, o.a8, o.eav);
		setBar(r.belv, o.a8, o.elv);
		setText(c.eav, dur(o.time_to_eav_s));
		setText(c.elv, dur(o.time_to_elv_s));
		const tools = o.tools.map((t) => t.device + ' ' + fmt(t.a8, 3) + ' (' +
			fmt(t.ahv, 2) + ' m/s², ' + dur(t.trigger_time_s) + ')');
		if (o.tools_total > o.tools.length) {
			tools.push('+' + (o.tools_total - o.tools.length) + ' more');
			if (!full)
				full = setTimeout(() => { full = null; refresh(); }, 1000);
		}
		setText(c.tools, tools.join(', ') || '–');
		empty.hidden = rows.size > 0;
	}
	async function refresh() {
		try {
			const doc = await getJSON('/api/operators');
			doc.operators.forEach(put);
			fullNote(doc, 'people\'s days');
		} catch (e) {
			/* shown by the banner */
		}
	}
	live((ev) => { if (ev.type === 'operator') put(ev.operator); }, refresh);
	refresh();
})();
